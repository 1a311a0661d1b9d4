// rlocp compiled core: the numeric model, read from Pinocchio's text serialization (no SX here).
#include <stdexcept>
#include <string>

#include "pinocchio/multibody.hpp"
#include "pinocchio/serialization.hpp"

namespace rlocp_bridge {

pinocchio::Model load_model(const std::string& text) {
  pinocchio::Model model;
  try {
    model.loadFromString(text);
  } catch (const std::exception& e) {
    throw std::invalid_argument(std::string("rlocp bridge: cannot read the serialized Pinocchio model: ") + e.what());
  }
  return model;
}

}  // namespace rlocp_bridge
