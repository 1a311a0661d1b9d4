cmake_minimum_required(VERSION 3.20)
project(rlocp_bridge LANGUAGES CXX)

# The Pinocchio–CasADi bridge, compiled against the headers and libraries that the
# PyPI wheels of pin/libpinocchio, casadi, cmeel-boost and cmeel-eigen ship.
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(Python 3.10 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 CONFIG REQUIRED)

execute_process(
  COMMAND "${Python_EXECUTABLE}" -c
    "import importlib.metadata as m; print(m.distribution('libpinocchio').locate_file('cmeel.prefix'))"
  OUTPUT_VARIABLE CMEEL_PREFIX OUTPUT_STRIP_TRAILING_WHITESPACE COMMAND_ERROR_IS_FATAL ANY)
execute_process(
  COMMAND "${Python_EXECUTABLE}" -c
    "import importlib.util, os; print(os.path.dirname(importlib.util.find_spec('casadi').origin))"
  OUTPUT_VARIABLE CASADI_DIR OUTPUT_STRIP_TRAILING_WHITESPACE COMMAND_ERROR_IS_FATAL ANY)
execute_process(
  COMMAND "${Python_EXECUTABLE}" -c
    "import importlib.metadata as m; print(m.version('pin') + ';' + m.version('casadi'))"
  OUTPUT_VARIABLE BUILD_VERSIONS OUTPUT_STRIP_TRAILING_WHITESPACE COMMAND_ERROR_IS_FATAL ANY)
list(GET BUILD_VERSIONS 0 PIN_BUILD_VERSION)
list(GET BUILD_VERSIONS 1 CASADI_BUILD_VERSION)
message(STATUS "rlocp bridge: cmeel prefix ${CMEEL_PREFIX}")
message(STATUS "rlocp bridge: casadi ${CASADI_BUILD_VERSION} in ${CASADI_DIR}, pin ${PIN_BUILD_VERSION}")

find_library(CASADI_LIB casadi PATHS "${CASADI_DIR}" NO_DEFAULT_PATH REQUIRED)

# One translation unit per algorithm (see rlocp/_bridge/bridge.hpp), so that they build in parallel.
# Listed longest first, as Ninja starts them in this order: configuration.cpp beside the precompiled
# header (it parses the header itself), then aba and kinematics, so the two jobs end together.
# Each needs up to about 1.2 GB of RAM; RLOCP_BRIDGE_JOBS caps how many Ninja (pip's default
# generator, otherwise nproc + 2 jobs) compiles at once. With make, pass -j or set
# CMAKE_BUILD_PARALLEL_LEVEL.
set(RLOCP_BRIDGE_JOBS 2 CACHE STRING "Most bridge translation units compiled at once (Ninja)")
set_property(GLOBAL APPEND PROPERTY JOB_POOLS rlocp_bridge=${RLOCP_BRIDGE_JOBS})
set(RLOCP_BRIDGE_SOURCES
  rlocp/_bridge/configuration.cpp rlocp/_bridge/aba.cpp rlocp/_bridge/kinematics.cpp
  rlocp/_bridge/rnea.cpp rlocp/_bridge/crba.cpp rlocp/_bridge/bridge.cpp)
# No link-time optimization: pybind11 adds -flto when this is unset, which moves the -O3 code
# generation of every translation unit into one serial link step.
option(CMAKE_INTERPROCEDURAL_OPTIMIZATION "Link-time optimization of the bridge" OFF)
pybind11_add_module(_core MODULE ${RLOCP_BRIDGE_SOURCES})
set_property(TARGET _core PROPERTY JOB_POOL_COMPILE rlocp_bridge)
target_include_directories(_core SYSTEM PRIVATE
  "${CMEEL_PREFIX}/include" "${CMEEL_PREFIX}/include/eigen3" "${CASADI_DIR}/include")
# The same defines as Pinocchio's own build (its exported pinocchio_headers target).
target_compile_definitions(_core PRIVATE
  BOOST_MPL_CFG_NO_PREPROCESSED_HEADERS BOOST_MPL_LIMIT_LIST_SIZE=30 BOOST_MPL_LIMIT_VECTOR_SIZE=30
  BOOST_FUSION_INVOKE_MAX_ARITY=12 BOOST_VARIANT_USE_RELAXED_GET_BY_DEFAULT
  RLOCP_PIN_BUILD_VERSION="${PIN_BUILD_VERSION}" RLOCP_CASADI_BUILD_VERSION="${CASADI_BUILD_VERSION}")
# The bridge builds each model's graphs once (0.2 s for a dual UR5 at -O0), so optimizing it buys
# nothing. Its compile time is Pinocchio's templates instantiated on SX (trimmed by the joint
# collection in bridge.hpp); the precompiled bridge.hpp saves each translation unit its parse.
# Measured figures: README.md, "The compiled bridge".
set(RLOCP_BRIDGE_OPT "-O0" CACHE STRING "Optimization flag of the bridge's translation units")
option(RLOCP_BRIDGE_PCH "Precompile rlocp/_bridge/bridge.hpp" ON)
target_compile_options(_core PRIVATE ${RLOCP_BRIDGE_OPT})
if(RLOCP_BRIDGE_PCH)
  target_precompile_headers(_core PRIVATE rlocp/_bridge/bridge.hpp)
  # The header compiles alone on one job; configuration.cpp, parsing the header itself, fills the
  # other job meanwhile instead of waiting for it.
  set_source_files_properties(rlocp/_bridge/configuration.cpp PROPERTIES SKIP_PRECOMPILE_HEADERS ON)
endif()
target_link_libraries(_core PRIVATE "${CASADI_LIB}")
# Find libcasadi at run time through the installed wheel beside rlocp in site-packages (Pinocchio
# and the Boost parts it uses here are header-only).
set_target_properties(_core PROPERTIES
  INSTALL_RPATH "$ORIGIN/../casadi"
  BUILD_WITH_INSTALL_RPATH ON)
install(TARGETS _core LIBRARY DESTINATION rlocp)
