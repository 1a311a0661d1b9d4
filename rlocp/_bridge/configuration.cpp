// rlocp compiled core: the model built from its spec and cast to SX, and integrate/difference on
// its configuration space.
#include "bridge.hpp"

#include <stdexcept>
#include <string>

#include "pinocchio/algorithm/joint-configuration.hpp"

namespace rlocp_bridge {
namespace {

void check_size(const std::vector<double>& data, std::size_t expected, const char* what) {
  if (data.size() != expected) {
    throw std::invalid_argument("rlocp bridge: the model spec has " + std::to_string(data.size()) + " numbers of " +
                                what + ", expected " + std::to_string(expected));
  }
}

Model build_model(const ModelSpec& spec) {
  const std::size_t n = spec.kinds.size();
  if (spec.parents.size() != n || spec.names.size() != n) {
    throw std::invalid_argument("rlocp bridge: the model spec has unequal numbers of joints, parents and names");
  }
  check_size(spec.axes, 3 * n, "axes");
  check_size(spec.placements, 12 * n, "placements");
  check_size(spec.inertias, 10 * n, "inertias");
  check_size(spec.gravity, 6, "gravity");
  Model model;
  for (std::size_t k = 0; k < n; ++k) {
    if (spec.parents[k] < 0 || static_cast<std::size_t>(spec.parents[k]) > k) {
      throw std::invalid_argument("rlocp bridge: joint '" + spec.names[k] + "' has a parent that is not before it");
    }
    Model::JointModel joint;
    switch (spec.kinds[k]) {
      case kRevolute:
        joint = pinocchio::JointModelRevoluteUnaligned(Eigen::Vector3d(&spec.axes[3 * k]));
        break;
      case kFreeFlyer:
        joint = pinocchio::JointModelFreeFlyer();
        break;
      case kPlanar:
        joint = pinocchio::JointModelPlanar();
        break;
      default:
        throw std::invalid_argument("rlocp bridge: joint '" + spec.names[k] + "' has an unknown kind");
    }
    const auto id = model.addJoint(static_cast<pinocchio::JointIndex>(spec.parents[k]), joint,
                                   placement_at(spec.placements, k), spec.names[k]);
    const double* I = &spec.inertias[10 * k];
    model.inertias[id] = pinocchio::Inertia(I[0], Eigen::Vector3d(I + 1),
                                            pinocchio::Symmetric3(I[4], I[5], I[6], I[7], I[8], I[9]));
  }
  check_size(spec.armature, static_cast<std::size_t>(model.nv), "armature");
  model.armature = Eigen::Map<const Eigen::VectorXd>(spec.armature.data(), model.nv);
  model.gravity = pinocchio::Motion(Eigen::Vector3d(&spec.gravity[0]), Eigen::Vector3d(&spec.gravity[3]));
  return model;
}

}  // namespace

pinocchio::SE3 placement_at(const std::vector<double>& data, std::size_t k) {
  const double* x = &data[12 * k];
  const Eigen::Matrix<double, 3, 3, Eigen::RowMajor> R(x);
  return pinocchio::SE3(Eigen::Matrix3d(R), Eigen::Vector3d(x + 9));
}

ADModel cast_model(const ModelSpec& spec) { return build_model(spec).cast<SX>(); }

void add_configuration(const ADModel& model, const Symbols& s, FunctionMap& out) {
  ConfigAD qn(model.nq);
  pinocchio::integrate(model, s.q_ad, s.dq_ad, qn);
  out["integrate"] = serialize(casadi::Function("integrate", {s.q, s.dq}, {to_sx(qn)}, {"q", "dq"}, {"q_next"}));
  TangentAD dv(model.nv);
  pinocchio::difference(model, s.q_ad, s.q1_ad, dv);
  out["difference"] = serialize(casadi::Function("difference", {s.q, s.q1}, {to_sx(dv)}, {"q0", "q1"}, {"dq"}));
}

}  // namespace rlocp_bridge
