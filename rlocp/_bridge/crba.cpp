// rlocp compiled core: the joint-space inertia matrix (CRBA) on SX, both triangles filled.
#include "bridge.hpp"

#include "pinocchio/algorithm/crba.hpp"

namespace rlocp_bridge {

void add_crba(const ADModel& model, const Symbols& s, FunctionMap& out) {
  ADData d(model);
  pinocchio::crba(model, d, s.q_ad, pinocchio::Convention::WORLD);
  d.M.triangularView<Eigen::StrictlyLower>() = d.M.transpose().triangularView<Eigen::StrictlyLower>();
  out["crba"] = serialize(casadi::Function("crba", {s.q}, {to_sx(d.M)}, {"q"}, {"M"}));
}

}  // namespace rlocp_bridge
