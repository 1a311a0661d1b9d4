// rlocp compiled core, shared declarations of its translation units.
//
// The bridge is split by algorithm so that its translation units compile in parallel: each
// algorithm's header and its instantiation on casadi::SX live in one file (aba.cpp, crba.cpp,
// rnea.cpp, kinematics.cpp, configuration.cpp); bridge.cpp holds the Python module and calls the
// others. The numeric model arrives as plain arrays (ModelSpec, packed by rlocp/bridge.py), so the
// bridge needs neither Boost.Serialization nor Pinocchio's default joint collection.
#pragma once

#include <map>
#include <string>
#include <vector>

#include <casadi/casadi.hpp>

#include "pinocchio/autodiff/casadi.hpp"
#include "pinocchio/multibody.hpp"

namespace rlocp_bridge {

//! The joint types of rlocp's robots: a planar or free-flyer root and revolute arm joints
//! (rlocp/models/urdf_chain.py accepts no other), an axis-aligned revolute joint (RX, RY, RZ) being
//! built as an unaligned one about the same axis. Pinocchio's algorithms are instantiated on SX for
//! these 3 types instead of the 25 of its default collection, which is most of the compile time.
//! The mimic type is named (Pinocchio's code refers to it) but is not in the variants: DataTpl looks
//! for mimic joints with boost::get, which BOOST_VARIANT_USE_RELAXED_GET_BY_DEFAULT (CMakeLists.txt)
//! lets answer "none" for a type outside the variant.
template <typename _Scalar, int _Options>
struct JointCollectionTpl {
  typedef _Scalar Scalar;
  static constexpr int Options = _Options;

  typedef pinocchio::JointModelRevoluteUnalignedTpl<Scalar, Options> JointModelRevoluteUnaligned;
  typedef pinocchio::JointModelFreeFlyerTpl<Scalar, Options> JointModelFreeFlyer;
  typedef pinocchio::JointModelPlanarTpl<Scalar, Options> JointModelPlanar;
  typedef pinocchio::JointModelMimicTpl<Scalar, Options, JointCollectionTpl> JointModelMimic;
  typedef boost::variant<JointModelRevoluteUnaligned, JointModelFreeFlyer, JointModelPlanar>
      JointModelVariant;

  typedef pinocchio::JointDataRevoluteUnalignedTpl<Scalar, Options> JointDataRevoluteUnaligned;
  typedef pinocchio::JointDataFreeFlyerTpl<Scalar, Options> JointDataFreeFlyer;
  typedef pinocchio::JointDataPlanarTpl<Scalar, Options> JointDataPlanar;
  typedef pinocchio::JointDataMimicTpl<Scalar, Options, JointCollectionTpl> JointDataMimic;
  typedef boost::variant<JointDataRevoluteUnaligned, JointDataFreeFlyer, JointDataPlanar>
      JointDataVariant;
};

using SX = casadi::SX;
using Model = pinocchio::ModelTpl<double, 0, JointCollectionTpl>;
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

//! Joint kinds of ModelSpec::kinds (the order of rlocp/bridge.py's _KINDS).
enum JointKind { kRevolute = 0, kFreeFlyer = 1, kPlanar = 2 };

//! A numeric model as flat arrays, joints 1..n in Pinocchio's order (parents before children).
//! Placements are 12 numbers each (rotation row-major, then translation), inertias 10 (mass, lever,
//! then the rotational inertia about the centre of mass as xx, yx, yy, zx, zy, zz), axes 3.
struct ModelSpec {
  std::vector<int> kinds, parents;
  std::vector<std::string> names;
  std::vector<double> axes, placements, inertias, armature, gravity;  // gravity: linear, angular
};

//! A frame wanted by add_kinematics: its parent joint and its placement in that joint.
struct FrameSpec {
  std::string name;
  int parent;
  pinocchio::SE3 placement;
};

//! The rigid transform of 12 numbers at data[12 k] (rotation row-major, then translation).
pinocchio::SE3 placement_at(const std::vector<double>& data, std::size_t k);
//! The model of a spec, cast to SX (configuration.cpp); throws std::invalid_argument on bad sizes.
ADModel cast_model(const ModelSpec& spec);

// Each adds its Functions to `out` (see rlocp/bridge.py for the names and shapes).
void add_aba(const ADModel& model, const Symbols& s, FunctionMap& out);
void add_crba(const ADModel& model, const Symbols& s, FunctionMap& out);
void add_rnea(const ADModel& model, const Symbols& s, FunctionMap& out);  // rnea and nle
void add_kinematics(const ADModel& model, const Symbols& s, const std::vector<FrameSpec>& frames,
                    FunctionMap& out);  // com, centroidal_map, placement_<frame>, jacobian_<frame>
void add_configuration(const ADModel& model, const Symbols& s, FunctionMap& out);  // integrate, difference

}  // namespace rlocp_bridge
