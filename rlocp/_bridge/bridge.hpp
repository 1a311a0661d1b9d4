// rlocp compiled core, shared declarations of its translation units.
//
// The bridge is split by algorithm so that its translation units compile in parallel: each
// algorithm's header and its instantiation on casadi::SX live in one file (aba.cpp, crba.cpp,
// rnea.cpp, kinematics.cpp, configuration.cpp); model_io.cpp reads the serialized double model
// (Boost.Serialization, no SX); bridge.cpp holds the Python module and calls the others.
#pragma once

#include <map>
#include <string>
#include <vector>

#include <casadi/casadi.hpp>

#include "pinocchio/autodiff/casadi.hpp"
#include "pinocchio/multibody.hpp"

namespace rlocp_bridge {

//! The joint types of rlocp's robots: a planar or free-flyer root and revolute arm joints
//! (rlocp/models/urdf_chain.py accepts no other). Pinocchio's algorithms are instantiated on SX for
//! these 6 types (and the mimic joint that its Data needs) instead of the 25 of its default collection, which is most of the compile time.
//! A model with another joint type is refused at run time (cast_model).
template <typename _Scalar, int _Options>
struct JointCollectionTpl {
  typedef _Scalar Scalar;
  static constexpr int Options = _Options;

  typedef pinocchio::JointModelRevoluteTpl<Scalar, Options, 0> JointModelRX;
  typedef pinocchio::JointModelRevoluteTpl<Scalar, Options, 1> JointModelRY;
  typedef pinocchio::JointModelRevoluteTpl<Scalar, Options, 2> JointModelRZ;
  typedef pinocchio::JointModelRevoluteUnalignedTpl<Scalar, Options> JointModelRevoluteUnaligned;
  typedef pinocchio::JointModelFreeFlyerTpl<Scalar, Options> JointModelFreeFlyer;
  typedef pinocchio::JointModelPlanarTpl<Scalar, Options> JointModelPlanar;
  // DataTpl's constructor looks for mimic joints, so the collection has the (unused) mimic type.
  typedef pinocchio::JointModelMimicTpl<Scalar, Options, JointCollectionTpl> JointModelMimic;
  typedef boost::variant<JointModelRX, JointModelRY, JointModelRZ, JointModelFreeFlyer, JointModelPlanar,
                         JointModelRevoluteUnaligned, boost::recursive_wrapper<JointModelMimic>>
      JointModelVariant;

  typedef pinocchio::JointDataRevoluteTpl<Scalar, Options, 0> JointDataRX;
  typedef pinocchio::JointDataRevoluteTpl<Scalar, Options, 1> JointDataRY;
  typedef pinocchio::JointDataRevoluteTpl<Scalar, Options, 2> JointDataRZ;
  typedef pinocchio::JointDataRevoluteUnalignedTpl<Scalar, Options> JointDataRevoluteUnaligned;
  typedef pinocchio::JointDataFreeFlyerTpl<Scalar, Options> JointDataFreeFlyer;
  typedef pinocchio::JointDataPlanarTpl<Scalar, Options> JointDataPlanar;
  typedef pinocchio::JointDataMimicTpl<Scalar, Options, JointCollectionTpl> JointDataMimic;
  typedef boost::variant<JointDataRX, JointDataRY, JointDataRZ, JointDataFreeFlyer, JointDataPlanar,
                         JointDataRevoluteUnaligned, boost::recursive_wrapper<JointDataMimic>>
      JointDataVariant;
};

using SX = casadi::SX;
using Model = pinocchio::Model;
using ADModel = pinocchio::ModelTpl<SX, 0, JointCollectionTpl>;
using ADData = pinocchio::DataTpl<SX, 0, JointCollectionTpl>;
using ConfigAD = ADModel::ConfigVectorType;
using TangentAD = ADModel::TangentVectorType;
//! {Function name: serialized casadi.Function}
using FunctionMap = std::map<std::string, std::string>;

//! The symbolic inputs shared by every Function, as casadi::SX and as Eigen vectors of SX.
struct Symbols {
  SX q, v, tau, a, dq, q1;
  ConfigAD q_ad, q1_ad;
  TangentAD v_ad, tau_ad, a_ad, dq_ad;
};

template <typename Mat>
SX to_sx(const Eigen::MatrixBase<Mat>& m) {
  SX out(m.rows(), m.cols());
  pinocchio::casadi::copy(m, out);
  return out;
}

inline std::string serialize(const casadi::Function& f) { return f.serialize(); }

//! Read a model written by Model::saveToString (model_io.cpp); throws std::invalid_argument.
Model load_model(const std::string& text);
//! The model on the trimmed joint collection, cast to SX (configuration.cpp); throws
//! std::invalid_argument for a joint type outside JointCollectionTpl.
ADModel cast_model(const Model& model);

// Each adds its Functions to `out` (see rlocp/bridge.py for the names and shapes).
void add_aba(const ADModel& model, const Symbols& s, FunctionMap& out);
void add_crba(const ADModel& model, const Symbols& s, FunctionMap& out);
void add_rnea(const ADModel& model, const Symbols& s, FunctionMap& out);  // rnea and nle
void add_kinematics(const ADModel& model, const Symbols& s, const std::vector<std::string>& frame_names,
                    FunctionMap& out);  // com, centroidal_map, placement_<frame>, jacobian_<frame>
void add_configuration(const ADModel& model, const Symbols& s, FunctionMap& out);  // integrate, difference

}  // namespace rlocp_bridge
