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

FunctionMap build_functions(const std::string& model_text, const std::vector<std::string>& frame_names) {
  const Model model = load_model(model_text);
  for (const auto& name : frame_names) {
    if (!model.existFrame(name)) throw std::invalid_argument("rlocp bridge: no frame named '" + name + "' in the model");
  }
  const ADModel ad_model = cast_model(model);
  const int nq = model.nq, nv = model.nv;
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
  add_kinematics(ad_model, s, frame_names, out);
  add_configuration(ad_model, s, out);
  return out;
}

}  // namespace
}  // namespace rlocp_bridge

PYBIND11_MODULE(_core, m) {
  m.doc() = "rlocp compiled bridge: Pinocchio algorithms on casadi::SX, serialized as casadi.Function.";
  m.def("build_functions", &rlocp_bridge::build_functions, py::arg("model_text"), py::arg("frame_names"),
        "Build the symbolic Functions of a serialized Pinocchio model. Returns {name: serialized Function}.");
  m.attr("pinocchio_header_version") = PINOCCHIO_VERSION;
  m.attr("casadi_header_version") = CASADI_VERSION_STRING;
  m.attr("pin_build_version") = RLOCP_PIN_BUILD_VERSION;
  m.attr("casadi_build_version") = RLOCP_CASADI_BUILD_VERSION;
  // Pinocchio's short names of the joint types the bridge is built for (bridge.hpp).
  m.attr("joint_types") = py::make_tuple("JointModelRX", "JointModelRY", "JointModelRZ", "JointModelFreeFlyer",
                                         "JointModelPlanar", "JointModelRevoluteUnaligned");
  py::register_exception<std::invalid_argument>(m, "BridgeError", PyExc_ValueError);
}
