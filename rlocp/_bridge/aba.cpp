// rlocp compiled core: forward dynamics (ABA) on SX.
#include "bridge.hpp"

#include "pinocchio/algorithm/aba.hpp"

namespace rlocp_bridge {

void add_aba(const ADModel& model, const Symbols& s, FunctionMap& out) {
  ADData d(model);
  // pinocchio::aba(..., Convention::WORLD) picks the convention at run time and so instantiates
  // both; the WORLD one alone is the same computation at two thirds of the compile time.
  pinocchio::impl::abaWorldConvention(model, d, s.q_ad, s.v_ad, s.tau_ad);
  out["aba"] = serialize(casadi::Function("aba", {s.q, s.v, s.tau}, {to_sx(d.ddq)}, {"q", "v", "tau"}, {"ddq"}));
}

}  // namespace rlocp_bridge
