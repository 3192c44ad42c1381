# libFuzzer targets of urgr. A standalone project, built with clang by scripts/fuzz.sh in its
# own folder (never part of the catkin build or of make test):
#   cmake -S fuzz -B build-fuzz -DCMAKE_CXX_COMPILER=clang++ [-DURGR_CATKIN_BUILD=build]
# The core sources are compiled again here with -fsanitize=fuzzer-no-link,address,undefined; OpenCV,
# yaml-cpp and the ROS libraries are the system ones (uninstrumented).
cmake_minimum_required(VERSION 3.16)
project(urgr_fuzz CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "urgr fuzz targets need clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++")
endif()
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()
get_filename_component(URGR_ROOT ${CMAKE_CURRENT_SOURCE_DIR}/.. ABSOLUTE)
# A catkin build folder of the package, for the generated message headers urgr_eval needs.
set(URGR_CATKIN_BUILD "${URGR_ROOT}/build" CACHE PATH "catkin build folder of urgr (devel/include)")

set(SANITIZE -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
add_compile_options(${SANITIZE} -fsanitize=fuzzer-no-link)
add_link_options(${SANITIZE})

find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs videoio dnn)
find_package(nlohmann_json 3 REQUIRED)
find_package(yaml-cpp REQUIRED)

file(GLOB_RECURSE URGR_CORE_SOURCES ${URGR_ROOT}/src/core/*.cpp)
list(FILTER URGR_CORE_SOURCES EXCLUDE REGEX "/(detector_decoders|gesture_models|robot_adapters)/")
add_library(urgr_core_fuzz STATIC ${URGR_CORE_SOURCES} core_targets.cpp)
# The detector decoders, gesture models and robot adapters register themselves at static
# initialisation and nothing refers to them by name: linked as objects, so that a static library
# cannot drop them.
file(GLOB URGR_DETECTOR_DECODER_SOURCES ${URGR_ROOT}/src/core/perception/detector_decoders/*.cpp
     ${URGR_ROOT}/src/core/perception/gesture_models/*.cpp ${URGR_ROOT}/src/core/behavior/robot_adapters/*.cpp)
add_library(urgr_detector_decoders_fuzz OBJECT ${URGR_DETECTOR_DECODER_SOURCES})
target_include_directories(urgr_detector_decoders_fuzz PRIVATE ${URGR_ROOT}/include ${OpenCV_INCLUDE_DIRS})
target_link_libraries(urgr_detector_decoders_fuzz PRIVATE nlohmann_json::nlohmann_json)
target_include_directories(urgr_core_fuzz PUBLIC ${URGR_ROOT}/include ${OpenCV_INCLUDE_DIRS} ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(urgr_core_fuzz PUBLIC ${OpenCV_LIBS} nlohmann_json::nlohmann_json yaml-cpp)
target_compile_definitions(urgr_core_fuzz PUBLIC URGR_SOURCE_DIR="${URGR_ROOT}")

foreach(target sidecar behavior_yaml behavior_messages crop recognizer)
  add_executable(fuzz_${target} fuzz_${target}.cpp)
  target_link_libraries(fuzz_${target} urgr_core_fuzz urgr_detector_decoders_fuzz -fsanitize=fuzzer)
endforeach()

# urgr_eval on fuzzed bags: its main() compiled in as urgr_eval_main, with the ROS libraries.
find_package(catkin QUIET COMPONENTS roscpp rosbag cv_bridge sensor_msgs std_msgs)
if(catkin_FOUND AND EXISTS ${URGR_CATKIN_BUILD}/devel/include/urgr/GestureLabel.h)
  add_executable(fuzz_eval_bag fuzz_eval_bag.cpp eval_bag.cpp ${URGR_ROOT}/src/tools/urgr_eval.cpp)
  set_source_files_properties(${URGR_ROOT}/src/tools/urgr_eval.cpp PROPERTIES COMPILE_DEFINITIONS main=urgr_eval_main)
  target_include_directories(fuzz_eval_bag PRIVATE ${URGR_ROOT}/src ${URGR_CATKIN_BUILD}/devel/include ${catkin_INCLUDE_DIRS})
  target_compile_definitions(fuzz_eval_bag PRIVATE URGR_MODELS_DIR="${URGR_ROOT}/models")
  target_link_libraries(fuzz_eval_bag urgr_core_fuzz urgr_detector_decoders_fuzz ${catkin_LIBRARIES} -fsanitize=fuzzer)
else()
  message(STATUS "urgr fuzz: no generated messages in ${URGR_CATKIN_BUILD}/devel/include: fuzz_eval_bag not built")
endif()
