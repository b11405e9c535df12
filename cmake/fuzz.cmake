# Fuzz targets: one per tests/fuzz/fuzz_<name>.cpp (each defines LLVMFuzzerTestOneInput).
#   GRASP_FUZZ=ON (clang only): libFuzzer binaries fuzz_<name>, every project target built with
#     -fsanitize=address,undefined (libraries also fuzzer-no-link, for coverage); run by scripts/fuzz.sh.
#   otherwise (any compiler): corpus replayers fuzz_replay_<name> (tests/fuzz/replay_main.cpp), and the
#     CTest tests Fuzz.replay_<name> that run tests/fuzz/corpus/<name> through them, so a fixed crash
#     stays fixed.
# Included at the end of CMakeLists.txt, after every other target exists.
option(GRASP_FUZZ "Build the libFuzzer targets (clang; -fsanitize=fuzzer,address,undefined)" OFF)

file(GLOB grasp_fuzz_srcs CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/tests/fuzz/fuzz_*.cpp)
# Each target links only the area it parses (train_config: grasp_train; torch_pickle: grasp_torch; the rest:
# data and robot).
set(grasp_fuzz_libs_default grasp_data grasp_robot grasp_common)
set(grasp_fuzz_libs_train_config grasp_train)
set(grasp_fuzz_libs_torch_pickle grasp_torch)
set(grasp_fuzz_corpus ${PROJECT_SOURCE_DIR}/tests/fuzz/corpus)

if(GRASP_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "GRASP_FUZZ=ON needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++ (scripts/fuzz.sh does this)")
  endif()
  # A UB report must stop the run (libFuzzer then saves the input), not just print.
  set(grasp_san -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  get_property(grasp_all_targets DIRECTORY ${PROJECT_SOURCE_DIR} PROPERTY BUILDSYSTEM_TARGETS)
  foreach(t ${grasp_all_targets})
    get_target_property(type ${t} TYPE)
    if(type STREQUAL "STATIC_LIBRARY")
      target_compile_options(${t} PRIVATE ${grasp_san} -fsanitize=fuzzer-no-link)
    elseif(type STREQUAL "EXECUTABLE")
      target_compile_options(${t} PRIVATE ${grasp_san})
      target_link_options(${t} PRIVATE ${grasp_san})
    endif()
  endforeach()
endif()

if(NOT GRASP_FUZZ AND GRASP_BUILD_TESTS AND grasp_fuzz_srcs)
  add_library(grasp_fuzz_replay_main OBJECT ${PROJECT_SOURCE_DIR}/tests/fuzz/replay_main.cpp)
endif()

foreach(src ${grasp_fuzz_srcs})
  get_filename_component(stem ${src} NAME_WE)
  string(REGEX REPLACE "^fuzz_" "" name ${stem})
  if(GRASP_FUZZ)
    set(exe fuzz_${name})
    add_executable(${exe} ${src})
    target_compile_options(${exe} PRIVATE ${grasp_san} -fsanitize=fuzzer)
    target_link_options(${exe} PRIVATE ${grasp_san} -fsanitize=fuzzer)
    # libFuzzer replays files given as arguments, so the same test works on the sanitized binary.
    set(replay_cmd ${exe} -runs=0 ${grasp_fuzz_corpus}/${name})
  elseif(GRASP_BUILD_TESTS)
    set(exe fuzz_replay_${name})
    add_executable(${exe} ${src} $<TARGET_OBJECTS:grasp_fuzz_replay_main>)
    set(replay_cmd ${exe} ${grasp_fuzz_corpus}/${name})
  else()
    continue()
  endif()
  target_include_directories(${exe} PRIVATE ${PROJECT_SOURCE_DIR}/tests ${PROJECT_SOURCE_DIR}/src)
  if(DEFINED grasp_fuzz_libs_${name})
    target_link_libraries(${exe} PRIVATE ${grasp_fuzz_libs_${name}})
  else()
    target_link_libraries(${exe} PRIVATE ${grasp_fuzz_libs_default})
  endif()
  target_compile_definitions(${exe} PRIVATE GRASP_FUZZ_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  if(GRASP_BUILD_TESTS)
    add_test(NAME Fuzz.replay_${name} COMMAND ${replay_cmd} WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
    set_tests_properties(Fuzz.replay_${name} PROPERTIES TIMEOUT 300)
  endif()
endforeach()
