// rlocp compiled core: Pinocchio's algorithms on casadi::SX, returned as serialized casadi.Function.
// The algorithms live in their own translation units (see bridge.hpp); this one is the Python module.
#include <stdexcept>
#include <string>
#include <vector>

#include <casadi/config.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "bridge.hpp"

namespace py = pybind11;

namespace rlocp_bridge {
namespace {

template <typename Vec>
Vec eigen_sym(const SX& s, Eigen::Index n) {
  Vec out(n);
  pinocchio::casadi::copy(s, out);
  return out;
}

FunctionMap build_functions(const ModelSpec& spec, const std::vector<std::string>& frame_names,
                            const std::vector<int>& frame_parents, const std::vector<double>& frame_placements) {
  if (frame_parents.size() != frame_names.size() || frame_placements.size() != 12 * frame_names.size()) {
    throw std::invalid_argument("rlocp bridge: unequal numbers of frame names, parents and placements");
  }
  const ADModel ad_model = cast_model(spec);
  std::vector<FrameSpec> frames;
  for (std::size_t k = 0; k < frame_names.size(); ++k) {
    if (frame_parents[k] < 0 || frame_parents[k] >= ad_model.njoints) {
      throw std::invalid_argument("rlocp bridge: frame '" + frame_names[k] + "' has no parent joint in the model");
    }
    frames.push_back({frame_names[k], frame_parents[k], placement_at(frame_placements, k)});
  }
  const int nq = ad_model.nq, nv = ad_model.nv;
  Symbols s;
  s.q = SX::sym("q", nq);
  s.v = SX::sym("v", nv);
  s.tau = SX::sym("tau", nv);
  s.a = SX::sym("a", nv);
  s.dq = SX::sym("dq", nv);
  s.q1 = SX::sym("q1", nq);
  s.q_ad = eigen_sym<ConfigAD>(s.q, nq);
  s.q1_ad = eigen_sym<ConfigAD>(s.q1, nq);
  s.v_ad = eigen_sym<TangentAD>(s.v, nv);
  s.tau_ad = eigen_sym<TangentAD>(s.tau, nv);
  s.a_ad = eigen_sym<TangentAD>(s.a, nv);
  s.dq_ad = eigen_sym<TangentAD>(s.dq, nv);

  FunctionMap out;
  add_aba(ad_model, s, out);
  add_crba(ad_model, s, out);
  add_rnea(ad_model, s, out);
  add_kinematics(ad_model, s, frames, out);
  add_configuration(ad_model, s, out);
  return out;
}

}  // namespace
}  // namespace rlocp_bridge

PYBIND11_MODULE(_core, m) {
  m.doc() = "rlocp compiled bridge: Pinocchio algorithms on casadi::SX, serialized as casadi.Function.";
  m.def(
      "build_functions",
      [](const std::vector<int>& kinds, const std::vector<int>& parents, const std::vector<std::string>& names,
         const std::vector<double>& axes, const std::vector<double>& placements, const std::vector<double>& inertias,
         const std::vector<double>& armature, const std::vector<double>& gravity,
         const std::vector<std::string>& frame_names, const std::vector<int>& frame_parents,
         const std::vector<double>& frame_placements) {
        const rlocp_bridge::ModelSpec spec{kinds, parents, names, axes, placements, inertias, armature, gravity};
        return rlocp_bridge::build_functions(spec, frame_names, frame_parents, frame_placements);
      },
      py::arg("kinds"), py::arg("parents"), py::arg("names"), py::arg("axes"), py::arg("placements"),
      py::arg("inertias"), py::arg("armature"), py::arg("gravity"), py::arg("frame_names"),
      py::arg("frame_parents"), py::arg("frame_placements"),
      "Build the symbolic Functions of a model given as flat arrays (rlocp.bridge packs them; see ModelSpec in "
      "bridge.hpp). Returns {name: serialized Function}.");
  m.attr("pinocchio_header_version") = PINOCCHIO_VERSION;
  m.attr("casadi_header_version") = CASADI_VERSION_STRING;
  m.attr("pin_build_version") = RLOCP_PIN_BUILD_VERSION;
  m.attr("casadi_build_version") = RLOCP_CASADI_BUILD_VERSION;
  // How build_functions takes the model (rlocp/bridge.py): flat arrays, not Model.saveToString().
  m.attr("model_input") = "spec";
  // Pinocchio's short names of the joint types the bridge builds (bridge.hpp; RX, RY, RZ as unaligned).
  m.attr("joint_types") = py::make_tuple("JointModelRX", "JointModelRY", "JointModelRZ", "JointModelFreeFlyer",
                                         "JointModelPlanar", "JointModelRevoluteUnaligned");
  py::register_exception<std::invalid_argument>(m, "BridgeError", PyExc_ValueError);
}
