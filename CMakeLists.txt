cmake_minimum_required(VERSION 3.16)
project(urgr)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()
add_compile_options(-Wall -Wextra)

option(URGR_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
if(URGR_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

set(URGR_ROS_COMPONENTS
  roscpp roslib std_msgs std_srvs sensor_msgs geometry_msgs nav_msgs visualization_msgs
  image_transport cv_bridge camera_info_manager tf2 tf2_ros tf2_geometry_msgs nodelet rosbag)
# catkin snapshots the environment (build/catkin_generated/setup_cached.sh, used by every ctest) when
# find_package(catkin) runs, and only lists devel folders that already exist then. In a fresh build
# folder the message Python package does not exist yet, so the snapshot had PYTHONPATH='' and every
# rostest failed with "No module named 'urgr'". Creating the folders first makes one configure enough.
set(URGR_DEVEL_PREFIX "${CMAKE_BINARY_DIR}/devel")
if(CATKIN_DEVEL_PREFIX)
  set(URGR_DEVEL_PREFIX "${CATKIN_DEVEL_PREFIX}")
endif()
file(MAKE_DIRECTORY "${URGR_DEVEL_PREFIX}/lib/python3/dist-packages" "${URGR_DEVEL_PREFIX}/lib/pkgconfig")
find_package(catkin REQUIRED COMPONENTS ${URGR_ROS_COMPONENTS} message_generation)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs videoio dnn)
find_package(nlohmann_json 3 REQUIRED)
find_package(yaml-cpp REQUIRED)

# ---------------------------------------------------------------- messages
add_message_files(FILES
  GestureStamped.msg
  StageTimings.msg
  GestureLabel.msg
  BehaviorState.msg
  BmsCmd.msg
  LED.msg
  HighCmd.msg
  Cartesian.msg
  IMU.msg
  MotorState.msg
  BmsState.msg
  HighState.msg
  NormalizedPointOfInterest2D.msg
  Skeleton2D.msg
  HandLandmarks2D.msg
  # <messages: add new .msg files above this line>
)
generate_messages(DEPENDENCIES std_msgs sensor_msgs geometry_msgs)

catkin_package(
  INCLUDE_DIRS include
  LIBRARIES urgr_core
  CATKIN_DEPENDS message_runtime ${URGR_ROS_COMPONENTS}
)

# ---------------------------------------------------------------- core library (ROS-free)
set(URGR_CORE_SOURCES
  src/core/common/exception_text.cpp
  src/core/common/gesture.cpp
  src/core/common/heap_tuning.cpp
  src/core/common/image_file.cpp
  src/core/common/package_files.cpp
  src/core/models/model_sidecar.cpp
  src/core/models/onnx_net.cpp
  src/core/models/sha256.cpp
  src/core/robot/behavior_command.cpp
  src/core/robot/go1_sim.cpp
  src/core/perception/annotate.cpp
  src/core/perception/async_person_search.cpp
  src/core/perception/camera_model.cpp
  src/core/perception/crop.cpp
  src/core/perception/degradation.cpp
  src/core/perception/detector_decoder.cpp
  src/core/perception/frame_source.cpp
  src/core/perception/gesture_classifier.cpp
  src/core/perception/gesture_model.cpp
  src/core/perception/hand_stage.cpp
  src/core/perception/model_manifest.cpp
  src/core/perception/person_detector.cpp
  src/core/perception/person_finder.cpp
  src/core/perception/pipelined_recognizer.cpp
  src/core/perception/pose_estimator.cpp
  src/core/perception/pose_reading.cpp
  src/core/perception/user_follower.cpp
  src/core/perception/scene_cut.cpp
  src/core/perception/hand_landmarks.cpp
  src/core/perception/recognizer.cpp
  src/core/perception/super_resolver.cpp
  src/core/behavior/behavior.cpp
  src/core/behavior/behavior_config.cpp
  src/core/behavior/behavior_input.cpp
  src/core/behavior/robot_adapter.cpp
  src/core/data/behavior_replay.cpp
  src/core/data/dataset.cpp
  src/core/data/evaluation.cpp
  # <core sources: add new src/core/<group>/*.cpp above this line>
)
# Detector decoders, gesture models and robot adapters register themselves (by a sidecar kind: their
# output.kind or the crop model's; by name): a new one is one file in its folder.
file(GLOB URGR_PLUGIN_SOURCES CONFIGURE_DEPENDS src/core/perception/detector_decoders/*.cpp
     src/core/perception/gesture_models/*.cpp src/core/behavior/robot_adapters/*.cpp)
list(APPEND URGR_CORE_SOURCES ${URGR_PLUGIN_SOURCES})
add_library(urgr_core ${URGR_CORE_SOURCES})
# No catkin include dirs here on purpose: the core must compile without ROS headers.
target_include_directories(urgr_core PUBLIC include ${OpenCV_INCLUDE_DIRS})
target_link_libraries(urgr_core PUBLIC ${OpenCV_LIBS} nlohmann_json::nlohmann_json yaml-cpp)
set_target_properties(urgr_core PROPERTIES POSITION_INDEPENDENT_CODE ON)

# ---------------------------------------------------------------- ROS wrappers, nodes, nodelets
# src: the ROS glue library's headers, as "urgr_ros/..."
include_directories(include src ${catkin_INCLUDE_DIRS} ${OpenCV_INCLUDE_DIRS})

# The ROS glue shared by each node and its nodelet (one implementation, two ways to run it).
add_library(urgr_ros
  src/urgr_ros/camera_ros.cpp
  src/urgr_ros/recognizer_ros.cpp
  src/urgr_ros/ros_params.cpp
  src/urgr_ros/param_tree.cpp
)
target_link_libraries(urgr_ros urgr_core ${catkin_LIBRARIES})
add_dependencies(urgr_ros ${PROJECT_NAME}_generate_messages_cpp)
set_target_properties(urgr_ros PROPERTIES POSITION_INDEPENDENT_CODE ON)

add_library(urgr_nodelets src/nodelets/camera_nodelet.cpp src/nodelets/recognizer_nodelet.cpp)
target_link_libraries(urgr_nodelets urgr_ros ${catkin_LIBRARIES})

add_executable(camera_node src/nodes/camera_node.cpp)
target_link_libraries(camera_node urgr_ros ${catkin_LIBRARIES})
add_executable(urgr_node src/nodes/urgr_node.cpp)
target_link_libraries(urgr_node urgr_ros ${catkin_LIBRARIES})
# Behaviour layer and Go1 simulator. With URGR_WITH_UNITREE_LEGGED_MSGS and the package
# found, both speak unitree_legged_msgs/HighCmd + HighState instead of urgr's field-identical copies.
option(URGR_WITH_UNITREE_LEGGED_MSGS "Publish unitree_legged_msgs/HighCmd when the package is found" ON)
set(URGR_GO1_MSG_TARGETS behavior_node go1_sim_node)
add_executable(behavior_node src/nodes/behavior_node.cpp)
add_executable(go1_sim_node src/nodes/go1_sim_node.cpp)
if(URGR_WITH_UNITREE_LEGGED_MSGS)
  find_package(unitree_legged_msgs QUIET)
endif()
foreach(target ${URGR_GO1_MSG_TARGETS})
  target_link_libraries(${target} urgr_ros ${catkin_LIBRARIES})
  add_dependencies(${target} ${PROJECT_NAME}_generate_messages_cpp)
  if(URGR_WITH_UNITREE_LEGGED_MSGS AND unitree_legged_msgs_FOUND)
    target_include_directories(${target} PRIVATE ${unitree_legged_msgs_INCLUDE_DIRS})
    target_compile_definitions(${target} PRIVATE URGR_WITH_UNITREE_LEGGED_MSGS)
  endif()
endforeach()
if(URGR_WITH_UNITREE_LEGGED_MSGS AND unitree_legged_msgs_FOUND)
  message(STATUS "urgr: behavior_node and go1_sim_node use unitree_legged_msgs/HighCmd and HighState")
else()
  message(STATUS "urgr: behavior_node and go1_sim_node use urgr/HighCmd and urgr/HighState")
endif()
install(TARGETS behavior_node go1_sim_node RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
# Live evaluation: matches urgr/gesture to urgr/GestureLabel by stamp, report at shutdown.
add_executable(evaluator_node src/nodes/evaluator_node.cpp)
target_link_libraries(evaluator_node urgr_ros ${catkin_LIBRARIES})
add_dependencies(evaluator_node ${PROJECT_NAME}_generate_messages_cpp)
target_compile_definitions(evaluator_node PRIVATE URGR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
install(TARGETS evaluator_node RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
# Dataset recorder: operator-set gesture + distance, frames saved in the dataset format.
add_executable(recorder_node src/nodes/recorder_node.cpp)
target_link_libraries(recorder_node urgr_ros ${catkin_LIBRARIES})
add_dependencies(recorder_node ${PROJECT_NAME}_generate_messages_cpp)
install(TARGETS recorder_node RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
# <nodes: add new node targets above this line>

# ---------------------------------------------------------------- command-line tools (no master)
add_executable(urgr_image src/tools/urgr_image.cpp)
target_link_libraries(urgr_image urgr_core)
target_compile_definitions(urgr_image PRIVATE URGR_MODELS_DIR="${PROJECT_SOURCE_DIR}/models")
add_executable(urgr_bench src/tools/urgr_bench.cpp)
target_link_libraries(urgr_bench urgr_core)
target_compile_definitions(urgr_bench PRIVATE URGR_MODELS_DIR="${PROJECT_SOURCE_DIR}/models")
# Person detector: recall by distance (plain pass vs small-person strategy) and latency per input size.
foreach(tool detector_eval bench_detector)
  add_executable(urgr_${tool} src/tools/${tool}.cpp)
  target_link_libraries(urgr_${tool} urgr_core)
  target_compile_definitions(urgr_${tool} PRIVATE URGR_MODELS_DIR="${PROJECT_SOURCE_DIR}/models")
endforeach()
# Offline evaluation and dataset <-> bag conversion: rosbag readers, so they link the ROS libraries.
foreach(tool urgr_eval urgr_dataset_bag)
  add_executable(${tool} src/tools/${tool}.cpp)
  target_link_libraries(${tool} urgr_core ${catkin_LIBRARIES})
  add_dependencies(${tool} ${PROJECT_NAME}_generate_messages_cpp)
  target_compile_definitions(${tool} PRIVATE URGR_MODELS_DIR="${PROJECT_SOURCE_DIR}/models"
                                             URGR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endforeach()
install(TARGETS urgr_eval urgr_dataset_bag RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
# Hand-crop placement, locator against body pose, on a labelled dataset.
add_executable(urgr_hand_placement src/tools/hand_placement.cpp)
target_link_libraries(urgr_hand_placement urgr_core)
target_compile_definitions(urgr_hand_placement PRIVATE URGR_MODELS_DIR="${PROJECT_SOURCE_DIR}/models")
# <tools: add new tool targets above this line>

install(TARGETS urgr_core urgr_ros urgr_nodelets camera_node urgr_node urgr_image urgr_hand_placement
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
install(DIRECTORY include/urgr/ DESTINATION ${CATKIN_PACKAGE_INCLUDE_DESTINATION})
# The Python nodes the launch files start and the scripts the tools run, beside the executables.
catkin_install_python(PROGRAMS scripts/markers_node.py scripts/demo_monitor.py scripts/plot_report.py
                      scripts/record_model_hash.py DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
install(DIRECTORY launch config models DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
install(FILES nodelet_plugins.xml DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})

# ---------------------------------------------------------------- tests
if(CATKIN_ENABLE_TESTING)
  find_package(rostest REQUIRED)
  find_package(GTest REQUIRED)
  # catkin_add_gtest links gtest without its main(); every urgr test binary uses gtest's main and
  # the core library. Use this instead of catkin_add_gtest.
  function(urgr_add_gtest target)
    catkin_add_gtest(${target} ${ARGN})
    target_link_libraries(${target} urgr_core GTest::gtest_main)
  endfunction()

  # Small ONNX test doubles, made by the test suite itself (never the shipped models).
  set(URGR_TEST_MODELS_DIR ${CMAKE_BINARY_DIR}/test_models)
  # The test models are built by the training code: remake them when it changes.
  file(GLOB URGR_TRAINING_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/training/urgr_train/*.py
     ${PROJECT_SOURCE_DIR}/include/urgr/gestures.def)
  add_custom_command(
    OUTPUT ${URGR_TEST_MODELS_DIR}/stamp
    COMMAND ${CMAKE_COMMAND} -E env PYTHONPATH=${PROJECT_SOURCE_DIR}
            /usr/bin/python3 ${PROJECT_SOURCE_DIR}/test/tools/make_test_models.py ${URGR_TEST_MODELS_DIR}
    COMMAND ${CMAKE_COMMAND} -E touch ${URGR_TEST_MODELS_DIR}/stamp
    DEPENDS ${PROJECT_SOURCE_DIR}/test/tools/make_test_models.py ${URGR_TRAINING_SOURCES}
    COMMENT "Making small test ONNX models in ${URGR_TEST_MODELS_DIR}")
  add_custom_target(urgr_test_models DEPENDS ${URGR_TEST_MODELS_DIR}/stamp)
  add_dependencies(tests urgr_test_models)

  urgr_add_gtest(test_core
    test/test_gesture.cpp
    test/test_crop.cpp
    test/test_model_sidecar.cpp
    test/test_camera_model.cpp
    test/test_recognizer.cpp
    test/test_model_files.cpp
    test/test_pose_reading.cpp
    test/test_nets.cpp
    test/test_pose_estimator.cpp
    test/test_gesture_model.cpp
    test/test_hand_landmarks.cpp
    test/test_hand_prior.cpp
    test/test_user_follower.cpp)
  target_link_libraries(test_core urgr_core)
  add_dependencies(test_core ${PROJECT_NAME}_generate_messages_cpp)
  target_compile_definitions(test_core PRIVATE
    URGR_SOURCE_DIR="${PROJECT_SOURCE_DIR}" URGR_TEST_MODELS_DIR="${URGR_TEST_MODELS_DIR}")

  # make demo, shortened: the clip through the whole graph ends with its summary.
  add_test(NAME demo_smoke COMMAND ${PROJECT_SOURCE_DIR}/test/tools/demo_smoke.sh ${CMAKE_BINARY_DIR})

  # The product speaks of the product: no development history (session or issue numbers) and no
  # development-machine paths in any tracked file.
  add_test(NAME no_history COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/test/tools/check_no_history.py
           --root ${PROJECT_SOURCE_DIR})
  # An installed package holds what a user runs (nodes, Python nodes, launch files, models).
  add_test(NAME install_tree COMMAND ${PROJECT_SOURCE_DIR}/test/tools/check_install.sh ${CMAKE_BINARY_DIR})
  # The core must stay ROS-free: fail the tests if a ROS header sneaks in.
  # The core's groups stay layered (include/urgr/<group>.hpp says what each owns).
  add_test(NAME include_layers COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/test/tools/check_include_layers.py
           --root ${PROJECT_SOURCE_DIR})
  add_test(NAME core_is_ros_free
    COMMAND ${PROJECT_SOURCE_DIR}/test/tools/check_core_is_ros_free.sh ${PROJECT_SOURCE_DIR})

  add_rostest(test/recognizer_graph.test ARGS test_models:=${URGR_TEST_MODELS_DIR})
  add_rostest(test/recognizer_graph_hand.test ARGS test_models:=${URGR_TEST_MODELS_DIR})
  add_rostest(test/camera_folder.test)
  # The launch files a user starts, on the models that ship (an image folder and a bag of demo frames).
  set(URGR_SHIPPED_INPUTS_DIR ${CMAKE_BINARY_DIR}/test_shipped_inputs)
  add_custom_command(
    OUTPUT ${URGR_SHIPPED_INPUTS_DIR}/clip.bag
    COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/test/tools/make_shipped_inputs.py ${URGR_SHIPPED_INPUTS_DIR}
    DEPENDS ${PROJECT_SOURCE_DIR}/test/tools/make_shipped_inputs.py
    COMMENT "Writing demo frames and a bag for the shipped-model launch tests")
  add_custom_target(urgr_shipped_inputs DEPENDS ${URGR_SHIPPED_INPUTS_DIR}/clip.bag)
  add_dependencies(tests urgr_shipped_inputs)
  foreach(launch urgr recognizer offline realtime)
    add_rostest(test/shipped_${launch}.test ARGS inputs:=${URGR_SHIPPED_INPUTS_DIR})
  endforeach()
  add_rostest(test/oversized_frame.test)
  add_rostest(test/nodelets.test ARGS test_models:=${URGR_TEST_MODELS_DIR})
  # Behaviour layer and Go1 simulator.
  urgr_add_gtest(test_behavior
    test/test_behavior.cpp
    test/test_behavior_input.cpp
    test/test_behavior_config.cpp
    test/test_behavior_go1_sim.cpp
    test/test_robot_adapters.cpp)
  target_link_libraries(test_behavior urgr_core)
  target_compile_definitions(test_behavior PRIVATE URGR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  foreach(scenario beckoning low_camera pointing thumbs_down tilt_and_stop flicker watchdog restart safety
                   disabled_start bad_config bad_inputs cmd_vel)
    add_rostest(test/behavior_${scenario}.test DEPENDENCIES behavior_node go1_sim_node)
  endforeach()
  # Real photos of people for the detector tests, copied from Debian packages (never committed), and
  # frames with a real pedestrian cut-out rendered at 20 m (scripts/detector_render.py).
  set(URGR_TEST_IMAGES_DIR ${CMAKE_BINARY_DIR}/test_images)
  add_custom_command(
    OUTPUT ${URGR_TEST_IMAGES_DIR}/stamp
    COMMAND ${PROJECT_SOURCE_DIR}/test/tools/fetch_test_images.sh ${URGR_TEST_IMAGES_DIR}
    COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/scripts/detector_render.py --images ${URGR_TEST_IMAGES_DIR}
            --out ${URGR_TEST_IMAGES_DIR}/rendered --distances 20 --per-distance 6
    COMMAND ${CMAKE_COMMAND} -E touch ${URGR_TEST_IMAGES_DIR}/stamp
    DEPENDS ${PROJECT_SOURCE_DIR}/test/tools/fetch_test_images.sh ${PROJECT_SOURCE_DIR}/scripts/detector_render.py
    COMMENT "Copying real test photos into ${URGR_TEST_IMAGES_DIR}, rendering far people")
  add_custom_target(urgr_test_images DEPENDS ${URGR_TEST_IMAGES_DIR}/stamp)
  add_dependencies(tests urgr_test_images)
  urgr_add_gtest(test_person_detector test/test_person_detector.cpp test/test_person_finder.cpp
    test/test_detector_decoder.cpp test/test_scene_cut.cpp)
  target_compile_definitions(test_person_detector PRIVATE
    URGR_SOURCE_DIR="${PROJECT_SOURCE_DIR}" URGR_TEST_IMAGES_DIR="${URGR_TEST_IMAGES_DIR}")
  # Evaluation metrics and the dataset folder format.
  urgr_add_gtest(test_evaluation test/test_evaluation.cpp test/test_dataset.cpp)
  # urgr_eval on a bag the test writes (a colour classifier it controls), dataset <-> bag round trip.
  add_dependencies(tests urgr_eval urgr_dataset_bag ${PROJECT_NAME}_generate_messages_py)
  add_test(NAME eval_tools
    COMMAND ${CATKIN_DEVEL_PREFIX}/env.sh /usr/bin/python3 ${PROJECT_SOURCE_DIR}/test/eval_tools_test.py
            $<TARGET_FILE_DIR:urgr_eval>)
  # Every command-line tool refuses a bad flag or value with exit 2 and a message naming it.
  add_dependencies(tests urgr_image urgr_detector_eval urgr_dataset_bag urgr_eval urgr_hand_placement urgr_bench)
  add_test(NAME tools_cli
    COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/test/tools_cli_test.py $<TARGET_FILE_DIR:urgr_image>)
  # urgr_image's --tiles / --score-threshold and urgr_eval's --score-threshold, on two demo frames.
  add_test(NAME detector_flags
    COMMAND ${CATKIN_DEVEL_PREFIX}/env.sh /usr/bin/python3 ${PROJECT_SOURCE_DIR}/test/detector_flags_test.py
            $<TARGET_FILE_DIR:urgr_image>)
  # The node's search schedule against every frame on a rendered clip whose arms rise over 0.4 s.
  add_test(NAME onset_schedule
    COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/test/onset_schedule_test.py $<TARGET_FILE_DIR:urgr_eval>
            ${CMAKE_BINARY_DIR}/test_onset_schedule)
  # urgr_bench with the shipped models on the demo clip: its JSON and --frames-out agree with the clip.
  add_test(NAME bench_tool
    COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/test/bench_tool_test.py $<TARGET_FILE_DIR:urgr_bench>)
  # The speed reference of urgr_bench: hand stage timed on the frames with a person, bad sidecars named.
  add_test(NAME reference_pipeline COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/test/reference_pipeline_test.py)
  set_tests_properties(reference_pipeline PROPERTIES ENVIRONMENT PYTHONPATH=${PROJECT_SOURCE_DIR})
  # One gesture list (include/urgr/common/gestures.def): messages, sidecars, behaviour YAML and Python agree.
  add_test(NAME gesture_list COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/test/gesture_list_test.py)
  set_tests_properties(gesture_list PROPERTIES ENVIRONMENT PYTHONPATH=${PROJECT_SOURCE_DIR})
  # The real-footage NONE clip maker (vtest.avi -> a dataset of NONE frames for urgr_eval).
  add_test(NAME real_none_clip COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/test/real_none_clip_test.py)
  # The colour classifier as a file for the live evaluator rostest.
  set(URGR_EVAL_TEST_MODELS_DIR ${CMAKE_BINARY_DIR}/test_models_eval)
  add_custom_command(
    OUTPUT ${URGR_EVAL_TEST_MODELS_DIR}/colour_classifier.onnx
    COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/test/tools/make_colour_classifier.py ${URGR_EVAL_TEST_MODELS_DIR}
    DEPENDS ${PROJECT_SOURCE_DIR}/test/tools/make_colour_classifier.py
    COMMENT "Making the colour test classifier in ${URGR_EVAL_TEST_MODELS_DIR}")
  add_custom_target(urgr_eval_test_models DEPENDS ${URGR_EVAL_TEST_MODELS_DIR}/colour_classifier.onnx)
  add_dependencies(tests urgr_eval_test_models evaluator_node)
  add_rostest(test/evaluator_live.test ARGS eval_models:=${URGR_EVAL_TEST_MODELS_DIR})
  add_dependencies(tests recorder_node)
  add_rostest(test/recorder.test ARGS eval_models:=${URGR_EVAL_TEST_MODELS_DIR})
  add_rostest(test/recorder_hand.test ARGS test_models:=${URGR_TEST_MODELS_DIR})
  add_rostest(test/overlay.test ARGS eval_models:=${URGR_EVAL_TEST_MODELS_DIR})
  # rviz with config/urgr.rviz under Xvfb: screenshot shows the user's box (skipped without Xvfb/rviz).
  add_test(NAME rviz_screenshot
    COMMAND ${CATKIN_DEVEL_PREFIX}/env.sh ${PROJECT_SOURCE_DIR}/test/tools/rviz_screenshot.sh ${URGR_EVAL_TEST_MODELS_DIR}
            ${CMAKE_BINARY_DIR}/test_results/rviz_overlay.png)
  set_tests_properties(rviz_screenshot PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 120)
  # Fuzz regressions: every committed fuzz finding and seed (fuzz/regressions, fuzz/corpus)
  # replayed through the libFuzzer targets' own entry points; the eval bags through the urgr_eval binary.
  urgr_add_gtest(test_fuzz_regressions test/test_fuzz_regressions.cpp fuzz/core_targets.cpp fuzz/eval_bag.cpp)
  target_include_directories(test_fuzz_regressions PRIVATE fuzz)
  target_link_libraries(test_fuzz_regressions ${catkin_LIBRARIES})
  add_dependencies(test_fuzz_regressions ${PROJECT_NAME}_generate_messages_cpp urgr_eval urgr_test_models
                   urgr_eval_test_models)
  target_compile_definitions(test_fuzz_regressions PRIVATE URGR_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    URGR_TEST_MODELS_DIR="${URGR_TEST_MODELS_DIR}" URGR_EVAL_TEST_MODELS_DIR="${URGR_EVAL_TEST_MODELS_DIR}"
    URGR_EVAL_BINARY="$<TARGET_FILE:urgr_eval>")
  # The recognizer pipelined over two threads: same results, same order as the sequential one.
  # The person search on every Nth frame and on its own thread: predicted boxes between searches,
  # one result per frame, no user once the newest search is too old.
  urgr_add_gtest(test_pipelined_recognizer test/test_pipelined_recognizer.cpp test/test_search_schedule.cpp)
  add_dependencies(test_pipelined_recognizer urgr_test_models)
  target_compile_definitions(test_pipelined_recognizer PRIVATE
    URGR_SOURCE_DIR="${PROJECT_SOURCE_DIR}" URGR_TEST_MODELS_DIR="${URGR_TEST_MODELS_DIR}")
  # The hand stage: hand crop rule vs the Python rule, both nets vs PyTorch, sidecar checks,
  # the recognizer (sequential and pipelined) with it.
  urgr_add_gtest(test_hand_stage test/test_hand_stage.cpp)
  add_dependencies(test_hand_stage urgr_test_models)
  target_compile_definitions(test_hand_stage PRIVATE
    URGR_SOURCE_DIR="${PROJECT_SOURCE_DIR}" URGR_TEST_MODELS_DIR="${URGR_TEST_MODELS_DIR}")
  # <tests: add new gtest/rostest targets above this line>
endif()
