// rlocp compiled core: inverse dynamics (RNEA) and the nonlinear effects on SX.
#include "bridge.hpp"

#include "pinocchio/algorithm/rnea.hpp"

namespace rlocp_bridge {

void add_rnea(const ADModel& model, const Symbols& s, FunctionMap& out) {
  {
    ADData d(model);
    pinocchio::nonLinearEffects(model, d, s.q_ad, s.v_ad);
    out["nle"] = serialize(casadi::Function("nle", {s.q, s.v}, {to_sx(d.nle)}, {"q", "v"}, {"nle"}));
  }
  {
    ADData d(model);
    pinocchio::rnea(model, d, s.q_ad, s.v_ad, s.a_ad);
    out["rnea"] = serialize(casadi::Function("rnea", {s.q, s.v, s.a}, {to_sx(d.tau)}, {"q", "v", "a"}, {"tau"}));
  }
}

}  // namespace rlocp_bridge
