// rlocp compiled core: the joint-space inertia matrix (CRBA) on SX, both triangles filled.
#include "bridge.hpp"

#include "pinocchio/algorithm/crba.hpp"

namespace rlocp_bridge {

void add_crba(const ADModel& model, const Symbols& s, FunctionMap& out) {
  ADData d(model);
  // As in aba.cpp: the WORLD convention alone, not crba's run-time choice of both.
  pinocchio::impl::crbaWorldConvention(model, d, s.q_ad);
  d.M.triangularView<Eigen::StrictlyLower>() = d.M.transpose().triangularView<Eigen::StrictlyLower>();
  out["crba"] = serialize(casadi::Function("crba", {s.q}, {to_sx(d.M)}, {"q"}, {"M"}));
}

}  // namespace rlocp_bridge
