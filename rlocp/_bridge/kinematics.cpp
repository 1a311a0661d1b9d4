// rlocp compiled core: centre of mass, centroidal map, frame placements and Jacobians on SX.
#include "bridge.hpp"

#include "pinocchio/algorithm/center-of-mass.hpp"
#include "pinocchio/algorithm/centroidal.hpp"
#include "pinocchio/algorithm/jacobian.hpp"
#include "pinocchio/algorithm/kinematics.hpp"

namespace rlocp_bridge {

void add_kinematics(const ADModel& model, const Symbols& s, const std::vector<FrameSpec>& frames,
                    FunctionMap& out) {
  const int nv = model.nv;
  {
    ADData d(model);
    pinocchio::centerOfMass(model, d, s.q_ad, false);
    out["com"] = serialize(casadi::Function("com", {s.q}, {to_sx(d.com[0])}, {"q"}, {"com"}));
  }
  {
    ADData d(model);
    pinocchio::computeCentroidalMap(model, d, s.q_ad);
    out["centroidal_map"] = serialize(casadi::Function("centroidal_map", {s.q}, {to_sx(d.Ag)}, {"q"}, {"Ag"}));
  }
  if (frames.empty()) return;
  ADData d(model);
  pinocchio::computeJointJacobians(model, d, s.q_ad);
  for (const auto& frame : frames) {
    const std::string& name = frame.name;
    const auto parent = static_cast<pinocchio::JointIndex>(frame.parent);
    // Placement of the frame from its parent joint: oMf = oMi[parent] * frame.placement.
    const pinocchio::SE3Tpl<SX> oMf = d.oMi[parent] * frame.placement.cast<SX>();
    const auto& joint_pos = d.oMi[parent].translation();
    ADData::Matrix6x J(6, nv);
    J.setZero();
    pinocchio::getJointJacobian(model, d, parent, pinocchio::LOCAL_WORLD_ALIGNED, J);
    // Shift the linear rows from the joint origin to the frame origin: v_f = v_j + w x (p_f - p_j).
    const Eigen::Matrix<SX, 3, 1> r = oMf.translation() - joint_pos;
    for (int k = 0; k < nv; ++k) {
      const Eigen::Matrix<SX, 3, 1> w = J.template block<3, 1>(3, k);
      J.template block<3, 1>(0, k) += w.cross(r);
    }
    out["placement_" + name] = serialize(casadi::Function(
        "placement_" + name, {s.q}, {to_sx(oMf.translation()), to_sx(oMf.rotation())}, {"q"}, {"p", "R"}));
    out["jacobian_" + name] = serialize(casadi::Function("jacobian_" + name, {s.q}, {to_sx(J)}, {"q"}, {"J"}));
  }
}

}  // namespace rlocp_bridge
