# ginnet.cpp: C++ training framework for generative robotic grasp detection (GI-NNet / RGI-NNet).
cmake_minimum_required(VERSION 3.22)
project(ginnet VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
# Keep our symbols out of the dynamic symbol table. We build Eigen with -march=native (64-byte
# alignment, hand-made aligned malloc) while liborocos-kdl was built with 16-byte alignment; an
# exported out-of-line copy of Eigen::internal::aligned_free in `grasp` would interpose on the
# library's own and free its buffers the wrong way ("double free or corruption" in KDL's LMA solver).
set(CMAKE_CXX_VISIBILITY_PRESET hidden)
set(CMAKE_VISIBILITY_INLINES_HIDDEN ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(GRASP_NATIVE "Compile with -march=native" ON)
option(GRASP_BUILD_TESTS "Build the GoogleTest suites" ON)
option(GRASP_BUILD_BENCH "Build the Google Benchmark targets" ON)
option(GRASP_MPI "Data-parallel training over MPI (mpirun -np P grasp train) when MPI is found" ON)

if(CMAKE_BUILD_TYPE STREQUAL "Release")
  add_compile_options(-O3)
endif()
if(GRASP_NATIVE)
  add_compile_options(-march=native)
endif()
add_compile_options(-Wall -Wextra -Wno-unused-parameter)

find_package(OpenMP REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs photo calib3d dnn)
find_package(nlohmann_json 3 REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(orocos_kdl REQUIRED)
find_package(Protobuf REQUIRED)  # ONNX export: the ModelProto classes of libonnx-dev need libprotobuf
find_package(ONNX REQUIRED)
find_library(CHOLMOD_LIB cholmod REQUIRED)
find_path(CHOLMOD_INCLUDE cholmod.h PATH_SUFFIXES suitesparse REQUIRED)

# ROS 1, optional: `grasp ros-node` (src/rosnode) is built when Debian's roscpp, gencpp and the message
# definitions are found (scripts/setup.sh installs them); everything else builds and runs without them.
option(GRASP_WITH_ROS "Build `grasp ros-node` when ROS 1 (Debian's roscpp) is found" ON)
set(GRASP_ROS_FOUND OFF)
if(GRASP_WITH_ROS)
  find_package(PkgConfig QUIET)
  if(PkgConfig_FOUND)
    pkg_check_modules(ROSCPP QUIET IMPORTED_TARGET roscpp)  # Debian's roscppConfig.cmake needs catkin packages it lacks
    # Debian ships pluginlib (ROS 2's 5.x, with roslib) without a pkg-config file, which image_transport.pc,
    # nodelet.pc and rosbag.pc require: a stand-in in the build folder names its headers and libraries.
    set(grasp_pc_dir ${CMAKE_BINARY_DIR}/pkgconfig)
    file(WRITE ${grasp_pc_dir}/pluginlib.pc
         "Name: pluginlib\nDescription: Debian's pluginlib (stand-in written by CMakeLists.txt)\nVersion: 5\n"
         "Cflags: -I/usr/include/pluginlib -I/usr/include/class_loader -I/usr/include/ament_index_cpp "
         "-I/usr/include/rcpputils -I/usr/include/rcutils\n"
         "Libs: -lclass_loader -lament_index_cpp -lrcpputils -lrcutils -lroslib -lconsole_bridge -ltinyxml2\n")
    set(ENV{PKG_CONFIG_PATH} "${grasp_pc_dir}:$ENV{PKG_CONFIG_PATH}")
    # The ROS conventions the node follows (docs/ros.md): tf2, message_filters, image_transport,
    # image_geometry, cv_bridge, nodelet. Part of the ROS requirement: without one the node is not built.
    pkg_check_modules(ROSNODE_DEPS QUIET IMPORTED_TARGET tf2_ros message_filters image_geometry image_transport
                      cv_bridge nodelet)
    # librosbag: only tests/rosnode links it (a bag written there, played back at several rates).
    pkg_check_modules(ROSBAG QUIET IMPORTED_TARGET rosbag)
  endif()
  find_program(GRASP_GENCPP gen_cpp.py PATHS /usr/lib/gencpp NO_DEFAULT_PATH)
  find_path(GRASP_GENCPP_TEMPLATES msg.h.template PATHS /usr/share/gencpp NO_DEFAULT_PATH)
  find_program(GRASP_ROS_PYTHON python3 PATHS /usr/bin NO_DEFAULT_PATH)  # the system one: genmsg is a Debian module
  set(grasp_ros_missing "")
  if(NOT ROSCPP_FOUND)
    list(APPEND grasp_ros_missing "roscpp (pkg-config)")
  endif()
  if(NOT ROSNODE_DEPS_FOUND)
    list(APPEND grasp_ros_missing "tf2_ros message_filters image_geometry image_transport cv_bridge nodelet (pkg-config)")
  endif()
  foreach(v GRASP_GENCPP GRASP_GENCPP_TEMPLATES GRASP_ROS_PYTHON)
    if(NOT ${v})
      list(APPEND grasp_ros_missing ${v})
    endif()
  endforeach()
  find_file(GRASP_ROS_SERIALIZATION_H ros/serialization.h)
  if(NOT GRASP_ROS_SERIALIZATION_H)
    list(APPEND grasp_ros_missing ros/serialization.h)
  endif()
  # The messages the node speaks, as definitions (Debian ros-*-msgs): their C++ headers are regenerated.
  set(grasp_ros_specs std_msgs/msg/Header std_msgs/msg/String geometry_msgs/msg/Point geometry_msgs/msg/Quaternion
      geometry_msgs/msg/Pose geometry_msgs/msg/PoseStamped sensor_msgs/msg/Image sensor_msgs/msg/JointState
      std_srvs/srv/Trigger std_srvs/srv/SetBool  # SetBool: what rosbag/player.h includes (the bag test)
      # what tf2_ros, image_transport, image_geometry, cv_bridge and nodelet include, and the node's new outputs
      std_msgs/msg/ColorRGBA std_msgs/msg/Empty geometry_msgs/msg/Vector3 geometry_msgs/msg/Transform
      geometry_msgs/msg/TransformStamped sensor_msgs/msg/CameraInfo sensor_msgs/msg/RegionOfInterest
      sensor_msgs/msg/CompressedImage tf2_msgs/msg/TFMessage tf2_msgs/srv/FrameGraph
      diagnostic_msgs/msg/KeyValue diagnostic_msgs/msg/DiagnosticStatus diagnostic_msgs/msg/DiagnosticArray
      visualization_msgs/msg/Marker)
  foreach(spec ${grasp_ros_specs})
    string(REGEX REPLACE "^.*/(msg|srv)/.*$" "\\1" ext ${spec})
    string(MAKE_C_IDENTIFIER "GRASP_ROS_DEF_${spec}" dv)
    find_file(${dv} ${spec}.${ext} PATHS /usr/share NO_DEFAULT_PATH)
    if(NOT ${dv})
      list(APPEND grasp_ros_missing /usr/share/${spec}.${ext})
    endif()
  endforeach()
  if(grasp_ros_missing)
    message(STATUS "ROS 1 not found (missing: ${grasp_ros_missing}): `grasp ros-node` is not built")
  else()
    set(GRASP_ROS_FOUND ON)
    message(STATUS "ROS 1: roscpp ${ROSCPP_VERSION}: building `grasp ros-node`")
  endif()
else()
  message(STATUS "ROS 1 off (GRASP_WITH_ROS=OFF): `grasp ros-node` is not built")
endif()

# One static library per source area, so a change in one area rebuilds only its dependants.
# Areas: common <- torch <- autograd <- nn/data/robot <- eval <- train; app (<- eval, robot: the
# frame path the CLI, the ROS node and Python share); rosnode (<- app) when ROS 1 is found; each
# globs its own folder.
function(grasp_area name)
  cmake_parse_arguments(A "" "EXCLUDE" "DEPS" ${ARGN})  # EXCLUDE: a regex of sources left out
  file(GLOB_RECURSE srcs CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/${name}/*.cpp)
  if(A_EXCLUDE)
    list(FILTER srcs EXCLUDE REGEX "${A_EXCLUDE}")
  endif()
  if(NOT srcs)
    set(srcs ${PROJECT_SOURCE_DIR}/cmake/empty.cpp)
  endif()
  add_library(grasp_${name} STATIC ${srcs})
  # Position-independent code: the Python extension (src/python) is a shared object linking these.
  set_target_properties(grasp_${name} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  target_include_directories(grasp_${name} PUBLIC ${PROJECT_SOURCE_DIR}/src)
  target_link_libraries(grasp_${name} PUBLIC ${A_DEPS})
endfunction()

grasp_area(common DEPS Eigen3::Eigen OpenMP::OpenMP_CXX nlohmann_json::nlohmann_json ${OpenCV_LIBS})
target_compile_definitions(grasp_common PUBLIC GRASP_VERSION="${PROJECT_VERSION}")
target_compile_definitions(grasp_common PRIVATE GRASP_DEFAULT_SHARED_DIR="${PROJECT_SOURCE_DIR}/../shared")
grasp_area(torch DEPS grasp_common)  # PyTorch files read without Python (zip, pickle, state dicts)
grasp_area(autograd DEPS grasp_common)
grasp_area(nn DEPS grasp_autograd grasp_torch)
grasp_area(data DEPS grasp_autograd ${CHOLMOD_LIB} yaml-cpp)
target_include_directories(grasp_data PUBLIC ${CHOLMOD_INCLUDE})
grasp_area(robot DEPS grasp_common yaml-cpp)
grasp_area(eval DEPS grasp_nn grasp_data)
grasp_area(app DEPS grasp_eval grasp_robot)  # app/predict_plan: the network, then the arm plan
grasp_area(train DEPS grasp_nn grasp_data grasp_eval yaml-cpp)
grasp_area(interop DEPS grasp_nn onnx)  # ONNX export: the only user of libonnx / protobuf
grasp_area(bench DEPS grasp_nn grasp_robot grasp_interop ${orocos_kdl_LIBRARIES})  # grasp bench / ik-bench: speed of the engine and the IK (against KDL, its only user), no training code
target_include_directories(grasp_bench PUBLIC ${orocos_kdl_INCLUDE_DIRS})
if(GRASP_MPI)
  set(MPI_CXX_SKIP_MPICXX ON)  # MPI's C API from C++, not the removed C++ bindings
  find_package(MPI COMPONENTS CXX)  # Debian's OpenMPI (libopenmpi-dev); without it: one process only
endif()
if(MPI_CXX_FOUND)
  target_link_libraries(grasp_train PUBLIC MPI::MPI_CXX)
  target_compile_definitions(grasp_train PRIVATE GRASP_HAVE_MPI=1)
  message(STATUS "grasp: data-parallel training over MPI ${MPI_CXX_VERSION}")
endif()

# src/label: `grasp label` (the labelling page) and `grasp suggest` (which image to label next). Its HTTP
# server (label/server.cpp) needs Debian's cpp-httplib (libcpp-httplib-dev, a compiled library whose
# pkg-config file gives its flags); without it `grasp label` says so and the rest builds.
find_package(PkgConfig QUIET)
if(PkgConfig_FOUND)
  pkg_check_modules(HTTPLIB QUIET IMPORTED_TARGET cpp-httplib)
endif()
if(HTTPLIB_FOUND)
  grasp_area(label DEPS grasp_app PkgConfig::HTTPLIB)
  target_compile_definitions(grasp_label PUBLIC GRASP_HAVE_HTTPLIB=1)
  # The page (src/label/page/) compiled in as string literals, regenerated when a page file changes.
  file(GLOB grasp_page_files CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/label/page/*)
  set(grasp_page_cpp ${CMAKE_BINARY_DIR}/generated_label/page_assets.cpp)
  add_custom_command(OUTPUT ${grasp_page_cpp}
                     COMMAND ${CMAKE_COMMAND} -DPAGE_DIR=${PROJECT_SOURCE_DIR}/src/label/page -DOUT=${grasp_page_cpp}
                             -P ${PROJECT_SOURCE_DIR}/cmake/embed_page.cmake
                     DEPENDS ${grasp_page_files} ${PROJECT_SOURCE_DIR}/cmake/embed_page.cmake
                     COMMENT "grasp label: embedding src/label/page")
  target_sources(grasp_label PRIVATE ${grasp_page_cpp})
  message(STATUS "grasp label: cpp-httplib ${HTTPLIB_VERSION}")
else()
  grasp_area(label DEPS grasp_app EXCLUDE "/server\\.cpp$")
  message(STATUS "cpp-httplib not found (apt-get install libcpp-httplib-dev): `grasp label` is built without its server")
endif()

# The one binary: every src/cli/cmd_*.cpp registers its subcommand at static-init time.
file(GLOB cli_srcs CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/cli/*.cpp)
# `grasp bench --onnx` runs ONNX Runtime through this script, found beside the binary.
configure_file(${PROJECT_SOURCE_DIR}/scripts/ort_run.js ${CMAKE_BINARY_DIR}/ort_run.js COPYONLY)
add_executable(grasp ${cli_srcs})
target_link_libraries(grasp PRIVATE grasp_bench grasp_interop grasp_label grasp_train grasp_app grasp_eval grasp_robot grasp_data grasp_nn CLI11::CLI11)

# The Python module `ginnet` (src/python, python/ginnet): built when pybind11 (Debian pybind11-dev) and
# Python's headers are found, into build/python/ginnet (PYTHONPATH=build/python); skipped otherwise.
option(GRASP_WITH_PYTHON "Build the Python module ginnet when pybind11 is found" ON)
if(GRASP_WITH_PYTHON)
  include(cmake/python.cmake)
else()
  message(STATUS "Python module off (GRASP_WITH_PYTHON=OFF): ginnet is not built")
endif()

if(GRASP_ROS_FOUND)
  # C++ message headers in build/generated, which comes before /usr/include:
  # - baxter_core_msgs/JointCommand: Debian has no baxter_core_msgs; gencpp writes it from our .msg.
  # - the std/geometry/sensor messages and std_srvs/Trigger, regenerated by Debian's gencpp 0.7.0 from
  #   Debian's own definitions: the packaged headers were made by an older gencpp with
  #   std::allocator<void>::rebind, which C++20 removed (same definitions, so the same MD5 sums;
  #   CTest RosMessages.RegeneratedHeadersHaveTheInstalledMd5Sums checks).
  # - ros/serialization.h: a copy of roscpp's with the same rebind spelled through std::allocator_traits.
  set(grasp_ros_gen ${CMAKE_BINARY_DIR}/generated)
  file(READ ${GRASP_ROS_SERIALIZATION_H} grasp_ser)
  string(REPLACE "typename ContainerAllocator::template rebind<T>::other"
                 "typename std::allocator_traits<ContainerAllocator>::template rebind_alloc<T>" grasp_ser "${grasp_ser}")
  # Its includes relative to /usr/include/ros still have to find the originals.
  string(REPLACE "#include \"roscpp_serialization_macros.h\"" "#include <ros/roscpp_serialization_macros.h>" grasp_ser "${grasp_ser}")
  string(REPLACE "#include \"serialized_message.h\"" "#include <ros/serialized_message.h>" grasp_ser "${grasp_ser}")
  file(WRITE ${CMAKE_BINARY_DIR}/serialization.h.tmp
       "// Generated by CMakeLists.txt from ${GRASP_ROS_SERIALIZATION_H}: allocator rebind through\n"
       "// std::allocator_traits (C++20 removed std::allocator<T>::rebind). Do not edit.\n#include <memory>\n${grasp_ser}")
  configure_file(${CMAKE_BINARY_DIR}/serialization.h.tmp ${grasp_ros_gen}/ros/serialization.h COPYONLY)
  set(grasp_ros_headers "")
  set(grasp_ros_includes -Istd_msgs:/usr/share/std_msgs/msg -Igeometry_msgs:/usr/share/geometry_msgs/msg
      -Isensor_msgs:/usr/share/sensor_msgs/msg -Itf2_msgs:/usr/share/tf2_msgs/msg
      -Idiagnostic_msgs:/usr/share/diagnostic_msgs/msg -Ivisualization_msgs:/usr/share/visualization_msgs/msg)
  foreach(spec ${grasp_ros_specs})
    string(REGEX REPLACE "^([^/]+)/(msg|srv)/([^/]+)$" "\\1" pkg ${spec})
    string(REGEX REPLACE "^([^/]+)/(msg|srv)/([^/]+)$" "\\2" ext ${spec})
    string(REGEX REPLACE "^([^/]+)/(msg|srv)/([^/]+)$" "\\3" name ${spec})
    set(outs ${grasp_ros_gen}/${pkg}/${name}.h)
    if(ext STREQUAL "srv")
      list(APPEND outs ${grasp_ros_gen}/${pkg}/${name}Request.h ${grasp_ros_gen}/${pkg}/${name}Response.h)
    endif()
    add_custom_command(
      OUTPUT ${outs}
      COMMAND ${GRASP_ROS_PYTHON} ${GRASP_GENCPP} /usr/share/${spec}.${ext} -p ${pkg} -o ${grasp_ros_gen}/${pkg}
              -e ${GRASP_GENCPP_TEMPLATES} ${grasp_ros_includes}
      DEPENDS /usr/share/${spec}.${ext}
      COMMENT "gencpp: ${pkg}/${name}.h")
    list(APPEND grasp_ros_headers ${outs})
  endforeach()
  add_custom_command(
    OUTPUT ${grasp_ros_gen}/baxter_core_msgs/JointCommand.h
    COMMAND ${GRASP_ROS_PYTHON} ${GRASP_GENCPP} ${PROJECT_SOURCE_DIR}/src/rosnode/msg/JointCommand.msg
            -p baxter_core_msgs -o ${grasp_ros_gen}/baxter_core_msgs -e ${GRASP_GENCPP_TEMPLATES}
    DEPENDS ${PROJECT_SOURCE_DIR}/src/rosnode/msg/JointCommand.msg
    COMMENT "gencpp: baxter_core_msgs/JointCommand.h")
  add_custom_target(grasp_ros_msgs DEPENDS ${grasp_ros_gen}/baxter_core_msgs/JointCommand.h ${grasp_ros_headers})
  grasp_area(rosnode EXCLUDE "nodelet\\.cpp$" DEPS grasp_app PkgConfig::ROSCPP PkgConfig::ROSNODE_DEPS)
  add_dependencies(grasp_rosnode grasp_ros_msgs)
  target_include_directories(grasp_rosnode BEFORE PUBLIC ${grasp_ros_gen})
  target_link_libraries(grasp PRIVATE grasp_rosnode)
  target_compile_definitions(grasp PRIVATE GRASP_HAVE_ROS=1)
  # The node as a nodelet (nodelet_plugins.xml, package.xml's export): build/lib/libgrasp_nodelet.so, found by
  # pluginlib through ROS_PACKAGE_PATH (this folder) and CMAKE_PREFIX_PATH (the build folder).
  add_library(grasp_nodelet SHARED ${PROJECT_SOURCE_DIR}/src/rosnode/nodelet.cpp)
  target_link_libraries(grasp_nodelet PRIVATE grasp_rosnode)
  set_target_properties(grasp_nodelet PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
endif()

if(GRASP_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  # One test executable per folder under tests/ (tests mirror src/).
  file(GLOB support_srcs CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/tests/support/*.cpp)
  add_library(grasp_test_support STATIC ${support_srcs} ${PROJECT_SOURCE_DIR}/cmake/empty.cpp)
  target_include_directories(grasp_test_support PUBLIC ${PROJECT_SOURCE_DIR}/tests ${PROJECT_SOURCE_DIR}/src)
  target_link_libraries(grasp_test_support PUBLIC GTest::gtest grasp_common)
  set(grasp_test_areas common torch autograd nn interop data eval robot app train bench label cli)
  if(GRASP_ROS_FOUND)
    list(APPEND grasp_test_areas rosnode)  # tests/rosnode: its own rosmaster on a free loopback port
  endif()
  foreach(area ${grasp_test_areas})
    file(GLOB_RECURSE tsrcs CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/tests/${area}/*.cpp)
    if(tsrcs)
      add_executable(test_${area} ${tsrcs})
      target_link_libraries(test_${area} PRIVATE grasp_test_support grasp_train grasp_app grasp_eval grasp_robot GTest::gtest_main)
      if(area STREQUAL "interop" OR area STREQUAL "bench")
        target_link_libraries(test_${area} PRIVATE grasp_${area})  # libonnx / KDL only where they are used
      endif()
      if(area STREQUAL "label")
        target_link_libraries(test_${area} PRIVATE grasp_label)  # and cpp-httplib (its client) when found
      endif()
      if(area STREQUAL "rosnode")
        target_link_libraries(test_${area} PRIVATE grasp_rosnode)
        add_dependencies(test_${area} grasp_ros_msgs)
        # The nodelet test loads build/lib/libgrasp_nodelet.so; the bag test needs librosbag (skipped without,
        # failed then under GRASP_REQUIRE_SHARED=1: scripts/setup.sh installs librosbag-dev).
        add_dependencies(test_${area} grasp_nodelet)
        if(ROSBAG_FOUND)
          add_executable(rosbag_play ${PROJECT_SOURCE_DIR}/tests/tools/rosbag_play.cpp)
          target_link_libraries(rosbag_play PRIVATE PkgConfig::ROSBAG PkgConfig::ROSCPP)
          target_include_directories(rosbag_play BEFORE PRIVATE ${grasp_ros_gen})
          add_dependencies(rosbag_play grasp_ros_msgs)
          add_dependencies(test_${area} rosbag_play)
          target_link_libraries(test_${area} PRIVATE PkgConfig::ROSBAG)
          target_compile_definitions(test_${area} PRIVATE GRASP_ROSBAG_PLAY="$<TARGET_FILE:rosbag_play>")
        endif()
        target_compile_definitions(test_${area} PRIVATE GRASP_TESTS_HAVE_ROSBAG=$<BOOL:${ROSBAG_FOUND}>)
      endif()
      target_compile_definitions(test_${area} PRIVATE GRASP_BINARY="$<TARGET_FILE:grasp>"
                                 GRASP_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                 GRASP_NODE_MODULES="${PROJECT_SOURCE_DIR}/build/npm/node_modules"
                                 GRASP_TESTS_HAVE_ROS=$<BOOL:${GRASP_ROS_FOUND}>)
      add_dependencies(test_${area} grasp)
      # GRASP_POISON_UNINIT: every new tensor starts as NaN, so a read of an unwritten value fails a test.
      if(area STREQUAL "rosnode")
        # The flood test measures the node's latency against a bound: nothing else runs beside it.
        gtest_discover_tests(test_${area} DISCOVERY_TIMEOUT 60 TEST_FILTER "-RosDeployment.Flood*"
                             PROPERTIES TIMEOUT 900 ENVIRONMENT "GRASP_POISON_UNINIT=1")
        gtest_discover_tests(test_${area} DISCOVERY_TIMEOUT 60 TEST_FILTER "RosDeployment.Flood*" TEST_LIST rosnode_serial_tests
                             PROPERTIES TIMEOUT 900 RUN_SERIAL TRUE ENVIRONMENT "GRASP_POISON_UNINIT=1")
      else()
        gtest_discover_tests(test_${area} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900 ENVIRONMENT "GRASP_POISON_UNINIT=1")
      endif()
    endif()
  endforeach()
  # The labelling page in a real browser (headless Chromium through chromedriver and python3-selenium):
  # skipped (77) without them, failed then under GRASP_REQUIRE_SHARED=1 (CI has them: scripts/setup.sh).
  if(HTTPLIB_FOUND)
    find_program(GRASP_SYSTEM_PYTHON python3 PATHS /usr/bin NO_DEFAULT_PATH)  # Debian's: python3-selenium is its module
    add_test(NAME LabelPage.BrowserDrawsAcceptsASuggestionAndSaves
             COMMAND ${GRASP_SYSTEM_PYTHON} ${PROJECT_SOURCE_DIR}/tests/label/browser_test.py)
    set_tests_properties(LabelPage.BrowserDrawsAcceptsASuggestionAndSaves PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77
                         ENVIRONMENT "GRASP_BINARY=$<TARGET_FILE:grasp>;GRASP_SOURCE_DIR=${PROJECT_SOURCE_DIR};OMP_WAIT_POLICY=passive")
  endif()
  # The exported graph through the ONNX project's own checker (Python, full check with shape inference).
  add_test(NAME OnnxExport.PythonCheckerFullCheck
           COMMAND sh -c "$<TARGET_FILE:grasp> export --checkpoint ${PROJECT_SOURCE_DIR}/models/ginnet_cornell75.safetensors --onnx onnx_check_b1.onnx && $<TARGET_FILE:grasp> export --checkpoint ${PROJECT_SOURCE_DIR}/models/ginnet_cornell75.safetensors --onnx onnx_check_bn.onnx --dynamic-batch --opset 17 && /usr/bin/python3 ${PROJECT_SOURCE_DIR}/scripts/check_onnx.py onnx_check_b1.onnx onnx_check_bn.onnx")
endif()

if(GRASP_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  file(GLOB bench_srcs CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/bench/*.cpp)
  # bench/onednn_ginnet.cpp, the oneDNN anchor (issue 22): GI-NNet written in oneDNN primitives. It links
  # oneDNN (Debian's libdnnl-dev), Google Benchmark, OpenMP and the header-only nlohmann_json, none of the
  # grasp libraries: the product never depends on oneDNN. Skipped when oneDNN is absent. Debian's dnnl
  # config requires OpenCL (ocl-icd-opencl-dev) and fails hard without it, so that is looked for first.
  set(GRASP_ONEDNN_BENCH OFF)
  find_package(OpenCL QUIET)
  if(OpenCL_FOUND)
    find_package(dnnl CONFIG QUIET)
  endif()
  if(dnnl_FOUND)
    set(GRASP_ONEDNN_BENCH ON)
    message(STATUS "grasp: oneDNN ${dnnl_VERSION} found, building bench/onednn_ginnet (the oneDNN anchor)")
  else()
    message(STATUS "grasp: oneDNN not found (apt-get install libdnnl-dev ocl-icd-opencl-dev): skipping bench/onednn_ginnet")
  endif()
  foreach(src ${bench_srcs})
    get_filename_component(bname ${src} NAME_WE)
    if(bname STREQUAL "onednn_ginnet")
      if(NOT GRASP_ONEDNN_BENCH)
        continue()
      endif()
      add_executable(${bname} ${src})
      target_link_libraries(${bname} PRIVATE DNNL::dnnl benchmark::benchmark OpenMP::OpenMP_CXX nlohmann_json::nlohmann_json)
      if(GRASP_BUILD_TESTS)
        # The oneDNN graph against PyTorch's golden forward, gradients and Adam step (the anchor is the same
        # network); skipped (77) without ../shared, failed then under GRASP_REQUIRE_SHARED=1.
        add_test(NAME OneDnnAnchor.ParityWithPyTorch COMMAND ${bname} --parity WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
        set_tests_properties(OneDnnAnchor.ParityWithPyTorch PROPERTIES TIMEOUT 600 SKIP_RETURN_CODE 77
                             ENVIRONMENT "OMP_WAIT_POLICY=passive")
      endif()
    else()
      add_executable(${bname} ${src})
      target_link_libraries(${bname} PRIVATE grasp_train grasp_eval grasp_robot benchmark::benchmark)
    endif()
    if(GRASP_BUILD_TESTS)
      # Smoke run in CTest: every case at least once, so a benchmark that breaks or crashes shows up
      # in CI (no timing thresholds: speed is read from the benchmark output, not asserted).
      add_test(NAME BenchSmoke.${bname} COMMAND ${bname} --benchmark_min_time=0.001
               WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
      set_tests_properties(BenchSmoke.${bname} PROPERTIES TIMEOUT 600 ENVIRONMENT "OMP_WAIT_POLICY=passive")
    endif()
  endforeach()
  if(GRASP_ROS_FOUND)
    # End-to-end latency of `grasp ros-node` through a real rosmaster (bench/ros; run from the repository root).
    add_executable(ros_latency_bench ${PROJECT_SOURCE_DIR}/bench/ros/ros_latency_bench.cpp)
    target_include_directories(ros_latency_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests)
    target_link_libraries(ros_latency_bench PRIVATE grasp_rosnode grasp_robot benchmark::benchmark)
    target_compile_definitions(ros_latency_bench PRIVATE GRASP_BINARY="$<TARGET_FILE:grasp>")
    add_dependencies(ros_latency_bench grasp grasp_ros_msgs)
    if(GRASP_BUILD_TESTS)
      add_test(NAME BenchSmoke.ros_latency_bench COMMAND ros_latency_bench --benchmark_min_time=0.001
               WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
      set_tests_properties(BenchSmoke.ros_latency_bench PROPERTIES TIMEOUT 600 ENVIRONMENT "OMP_WAIT_POLICY=passive")
    endif()
  endif()
endif()

# --- fuzz targets (tests/fuzz, scripts/fuzz.sh) ---
include(cmake/fuzz.cmake)
