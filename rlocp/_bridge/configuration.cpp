// rlocp compiled core: the model cast to SX, and integrate/difference on its configuration space.
#include "bridge.hpp"

#include <stdexcept>
#include <string>

#include "pinocchio/algorithm/joint-configuration.hpp"

namespace rlocp_bridge {

ADModel cast_model(const Model& model) {
  pinocchio::ModelTpl<double, 0, JointCollectionTpl> trimmed;
  try {
    trimmed = model;
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("rlocp bridge: the model has a joint type the bridge does not build "
                                            "(planar/free-flyer root and revolute joints only): ") + e.what());
  }
  return trimmed.cast<SX>();
}

void add_configuration(const ADModel& model, const Symbols& s, FunctionMap& out) {
  ConfigAD qn(model.nq);
  pinocchio::integrate(model, s.q_ad, s.dq_ad, qn);
  out["integrate"] = serialize(casadi::Function("integrate", {s.q, s.dq}, {to_sx(qn)}, {"q", "dq"}, {"q_next"}));
  TangentAD dv(model.nv);
  pinocchio::difference(model, s.q_ad, s.q1_ad, dv);
  out["difference"] = serialize(casadi::Function("difference", {s.q, s.q1}, {to_sx(dv)}, {"q0", "q1"}, {"dq"}));
}

}  // namespace rlocp_bridge
