# Hardware layer: protocol codec, serial port on a pty pair, kinematics, vision.
hec_add_test(test_aesop_codec test_aesop_codec.cpp LIBS hec_hw)
hec_add_test(test_serial_pty test_serial_pty.cpp LIBS hec_hw)
hec_add_test(test_kinematics test_kinematics.cpp LIBS hec_hw)
hec_add_test(test_chessboard_visp test_chessboard_visp.cpp LIBS hec_hw)
hec_add_test(test_detect_visp_cli test_detect_visp_cli.cpp LIBS hec_hw)
add_dependencies(test_detect_visp_cli hec)
hec_add_test(test_synthetic_camera test_synthetic_camera.cpp LIBS hec_hw)
hec_add_test(test_sim_robot test_sim_robot.cpp LIBS hec_hw)
hec_add_test(test_exposure test_exposure.cpp LIBS hec_hw)
# One entry per recording (5 test cases), run beside the other tests: the recorder takes an
# image again when its bracket of joint readings was held up, and the stream recording leaves
# out readings with a slow round trip, so a loaded machine costs time, not accuracy.
hec_add_test(test_record test_record.cpp LIBS hec_hw SHARDS 6 TIMEOUT 1800)
add_dependencies(test_record hec)
hec_add_test(test_image_criterion test_image_criterion.cpp LIBS hec_hw)
hec_add_test(test_image_cli test_image_cli.cpp LIBS hec_hw)
add_dependencies(test_image_cli hec)
hec_add_test(test_target_types test_target_types.cpp LIBS hec_hw)
add_dependencies(test_target_types hec)
