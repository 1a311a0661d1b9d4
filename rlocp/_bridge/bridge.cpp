// rlocp compiled core: Pinocchio's algorithms on casadi::SX, returned as serialized casadi.Function.
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <casadi/casadi.hpp>
#include <casadi/config.h>

#include "pinocchio/autodiff/casadi.hpp"
#include "pinocchio/multibody.hpp"
#include "pinocchio/serialization.hpp"
#include "pinocchio/algorithm/aba.hpp"
#include "pinocchio/algorithm/crba.hpp"
#include "pinocchio/algorithm/rnea.hpp"
#include "pinocchio/algorithm/kinematics.hpp"
#include "pinocchio/algorithm/jacobian.hpp"
#include "pinocchio/algorithm/center-of-mass.hpp"
#include "pinocchio/algorithm/centroidal.hpp"
#include "pinocchio/algorithm/joint-configuration.hpp"

#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

namespace py = pybind11;

using SX = casadi::SX;
using Model = pinocchio::Model;
using ADModel = pinocchio::ModelTpl<SX>;
using ADData = pinocchio::DataTpl<SX>;

namespace {

template <typename Vec>
Vec eigen_sym(const SX& s, Eigen::Index n) {
  Vec out(n);
  pinocchio::casadi::copy(s, out);
  return out;
}

template <typename Mat>
SX to_sx(const Eigen::MatrixBase<Mat>& m) {
  SX out(m.rows(), m.cols());
  pinocchio::casadi::copy(m, out);
  return out;
}

std::string serialize(const casadi::Function& f) { return f.serialize(); }

Model load_model(const std::string& text) {
  Model model;
  try {
    model.loadFromString(text);
  } catch (const std::exception& e) {
    throw std::invalid_argument(std::string("rlocp bridge: cannot read the serialized Pinocchio model: ") + e.what());
  }
  return model;
}

// Placement of a frame from its parent joint: oMf = oMi[parent] * frame.placement.
pinocchio::SE3Tpl<SX> frame_placement(const ADModel& ad_model, const ADData& ad_data, std::size_t fid) {
  const auto& frame = ad_model.frames[fid];
  return ad_data.oMi[frame.parentJoint] * frame.placement;
}

std::map<std::string, std::string> build_functions(const std::string& model_text,
                                                   const std::vector<std::string>& frame_names) {
  const Model model = load_model(model_text);
  for (const auto& name : frame_names) {
    if (!model.existFrame(name)) throw std::invalid_argument("rlocp bridge: no frame named '" + name + "' in the model");
  }
  const ADModel ad_model = model.cast<SX>();
  using ConfigAD = ADModel::ConfigVectorType;
  using TangentAD = ADModel::TangentVectorType;
  const int nq = model.nq, nv = model.nv;

  SX q = SX::sym("q", nq), v = SX::sym("v", nv), tau = SX::sym("tau", nv), a = SX::sym("a", nv);
  SX dq = SX::sym("dq", nv), q1 = SX::sym("q1", nq);
  ConfigAD q_ad = eigen_sym<ConfigAD>(q, nq), q1_ad = eigen_sym<ConfigAD>(q1, nq);
  TangentAD v_ad = eigen_sym<TangentAD>(v, nv), tau_ad = eigen_sym<TangentAD>(tau, nv);
  TangentAD a_ad = eigen_sym<TangentAD>(a, nv), dq_ad = eigen_sym<TangentAD>(dq, nv);

  std::map<std::string, std::string> out;
  {
    ADData d(ad_model);
    pinocchio::aba(ad_model, d, q_ad, v_ad, tau_ad, pinocchio::Convention::WORLD);
    out["aba"] = serialize(casadi::Function("aba", {q, v, tau}, {to_sx(d.ddq)}, {"q", "v", "tau"}, {"ddq"}));
  }
  {
    ADData d(ad_model);
    pinocchio::crba(ad_model, d, q_ad, pinocchio::Convention::WORLD);
    d.M.triangularView<Eigen::StrictlyLower>() = d.M.transpose().triangularView<Eigen::StrictlyLower>();
    out["crba"] = serialize(casadi::Function("crba", {q}, {to_sx(d.M)}, {"q"}, {"M"}));
  }
  {
    ADData d(ad_model);
    pinocchio::nonLinearEffects(ad_model, d, q_ad, v_ad);
    out["nle"] = serialize(casadi::Function("nle", {q, v}, {to_sx(d.nle)}, {"q", "v"}, {"nle"}));
  }
  {
    ADData d(ad_model);
    pinocchio::rnea(ad_model, d, q_ad, v_ad, a_ad);
    out["rnea"] = serialize(casadi::Function("rnea", {q, v, a}, {to_sx(d.tau)}, {"q", "v", "a"}, {"tau"}));
  }
  {
    ADData d(ad_model);
    pinocchio::centerOfMass(ad_model, d, q_ad, false);
    out["com"] = serialize(casadi::Function("com", {q}, {to_sx(d.com[0])}, {"q"}, {"com"}));
  }
  {
    ADData d(ad_model);
    pinocchio::computeCentroidalMap(ad_model, d, q_ad);
    out["centroidal_map"] = serialize(casadi::Function("centroidal_map", {q}, {to_sx(d.Ag)}, {"q"}, {"Ag"}));
  }
  {
    ConfigAD qn(nq);
    pinocchio::integrate(ad_model, q_ad, dq_ad, qn);
    out["integrate"] = serialize(casadi::Function("integrate", {q, dq}, {to_sx(qn)}, {"q", "dq"}, {"q_next"}));
    TangentAD dv(nv);
    pinocchio::difference(ad_model, q_ad, q1_ad, dv);
    out["difference"] = serialize(casadi::Function("difference", {q, q1}, {to_sx(dv)}, {"q0", "q1"}, {"dq"}));
  }
  if (!frame_names.empty()) {
    ADData d(ad_model);
    pinocchio::computeJointJacobians(ad_model, d, q_ad);
    for (const auto& name : frame_names) {
      const std::size_t fid = model.getFrameId(name);
      const auto oMf = frame_placement(ad_model, d, fid);
      const auto& joint_pos = d.oMi[model.frames[fid].parentJoint].translation();
      ADData::Matrix6x J(6, nv);
      J.setZero();
      pinocchio::getJointJacobian(ad_model, d, model.frames[fid].parentJoint, pinocchio::LOCAL_WORLD_ALIGNED, J);
      // Shift the linear rows from the joint origin to the frame origin: v_f = v_j + w x (p_f - p_j).
      const Eigen::Matrix<SX, 3, 1> r = oMf.translation() - joint_pos;
      for (int k = 0; k < nv; ++k) {
        const Eigen::Matrix<SX, 3, 1> w = J.template block<3, 1>(3, k);
        J.template block<3, 1>(0, k) += w.cross(r);
      }
      out["placement_" + name] = serialize(casadi::Function(
          "placement_" + name, {q}, {to_sx(oMf.translation()), to_sx(oMf.rotation())}, {"q"}, {"p", "R"}));
      out["jacobian_" + name] =
          serialize(casadi::Function("jacobian_" + name, {q}, {to_sx(J)}, {"q"}, {"J"}));
    }
  }
  return out;
}

}  // namespace

PYBIND11_MODULE(_core, m) {
  m.doc() = "rlocp compiled bridge: Pinocchio algorithms on casadi::SX, serialized as casadi.Function.";
  m.def("build_functions", &build_functions, py::arg("model_text"), py::arg("frame_names"),
        "Build the symbolic Functions of a serialized Pinocchio model. Returns {name: serialized Function}.");
  m.attr("pinocchio_header_version") = PINOCCHIO_VERSION;
  m.attr("casadi_header_version") = CASADI_VERSION_STRING;
  m.attr("pin_build_version") = RLOCP_PIN_BUILD_VERSION;
  m.attr("casadi_build_version") = RLOCP_CASADI_BUILD_VERSION;
  py::register_exception<std::invalid_argument>(m, "BridgeError", PyExc_ValueError);
}
