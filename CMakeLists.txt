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
find_library(BOOST_SERIALIZATION_LIB boost_serialization PATHS "${CMEEL_PREFIX}/lib" NO_DEFAULT_PATH REQUIRED)

pybind11_add_module(_core MODULE rlocp/_bridge/bridge.cpp)
target_include_directories(_core SYSTEM PRIVATE
  "${CMEEL_PREFIX}/include" "${CMEEL_PREFIX}/include/eigen3" "${CASADI_DIR}/include")
# The same defines as Pinocchio's own build (its exported pinocchio_headers target).
target_compile_definitions(_core PRIVATE
  BOOST_MPL_CFG_NO_PREPROCESSED_HEADERS BOOST_MPL_LIMIT_LIST_SIZE=30 BOOST_MPL_LIMIT_VECTOR_SIZE=30
  BOOST_FUSION_INVOKE_MAX_ARITY=12
  RLOCP_PIN_BUILD_VERSION="${PIN_BUILD_VERSION}" RLOCP_CASADI_BUILD_VERSION="${CASADI_BUILD_VERSION}")
target_compile_options(_core PRIVATE -O1)
target_link_libraries(_core PRIVATE "${CASADI_LIB}" "${BOOST_SERIALIZATION_LIB}")
# Find libcasadi and boost at run time through the installed wheels beside rlocp in site-packages.
set_target_properties(_core PROPERTIES
  INSTALL_RPATH "$ORIGIN/../casadi;$ORIGIN/../cmeel.prefix/lib"
  BUILD_WITH_INSTALL_RPATH ON)
install(TARGETS _core LIBRARY DESTINATION rlocp)
