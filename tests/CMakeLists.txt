# Integration tests: layering rules, replay determinism, vcan tests (through tests/vcan/vcan-run).
add_test(NAME systemd_units_are_hardened_notify_and_restarted
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/systemd_units_test.sh ${PROJECT_SOURCE_DIR})
set_tests_properties(systemd_units_are_hardened_notify_and_restarted PROPERTIES LABELS integration SKIP_RETURN_CODE 77)
add_test(NAME layering_rules_hold
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -P ${CMAKE_CURRENT_SOURCE_DIR}/layering.cmake)
set_tests_properties(layering_rules_hold PROPERTIES LABELS unit)
add_test(NAME dbc_names_live_only_in_the_messages_layer
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -P ${CMAKE_CURRENT_SOURCE_DIR}/schema_names.cmake)
set_tests_properties(dbc_names_live_only_in_the_messages_layer PROPERTIES LABELS unit)

# The targets `target` links, transitively through rimodo's own libraries (imported ones are listed,
# not followed): what the daemon link test checks CMake's side of.
function(rimodo_link_closure target out)
  set(seen "")
  set(todo ${target})
  while(todo)
    list(POP_FRONT todo t)
    if(t IN_LIST seen)
      continue()
    endif()
    list(APPEND seen ${t})
    if(NOT TARGET ${t} OR NOT t MATCHES "^rimodo")
      continue()
    endif()
    get_target_property(libs ${t} LINK_LIBRARIES)
    get_target_property(ilibs ${t} INTERFACE_LINK_LIBRARIES)
    foreach(l IN LISTS libs ilibs)
      string(REGEX REPLACE "^\\$<LINK_ONLY:(.*)>$" "\\1" l "${l}")
      if(l AND NOT l MATCHES "-NOTFOUND$" AND NOT l MATCHES "^\\$<")
        list(APPEND todo ${l})
      endif()
    endforeach()
  endwhile()
  list(REMOVE_ITEM seen ${target})
  set(${out} ${seen} PARENT_SCOPE)
endfunction()

# rimodod, the binary deploy/ starts, carries only the daemons: not sim/, the plotter, eval or the
# simulation drivers, neither in its CMake link nor among its symbols.
if(TARGET rimodod)
  rimodo_link_closure(rimodod rimodod_links)
  string(REPLACE ";" "," rimodod_links "${rimodod_links}")
  add_test(NAME daemon_link_carries_only_the_daemons
    COMMAND ${CMAKE_COMMAND} -DBINARY=$<TARGET_FILE:rimodod> -DNM=${CMAKE_NM} "-DLINKED=${rimodod_links}"
            -P ${CMAKE_CURRENT_SOURCE_DIR}/daemon_link.cmake)
  set_tests_properties(daemon_link_carries_only_the_daemons PROPERTIES LABELS integration)
endif()

# rimodo, the front end that runs decode, dbc check and encode itself (service/cli/front_main.cc),
# carries only dbc/ and can/: not Ceres and its solver stack, in its link, its NEEDED or its symbols.
if(TARGET rimodo AND TARGET rimodo-full)
  rimodo_link_closure(rimodo rimodo_front_links)
  string(REPLACE ";" "," rimodo_front_links "${rimodo_front_links}")
  add_test(NAME dbc_front_end_links_no_ceres
    COMMAND ${CMAKE_COMMAND} -DBINARY=$<TARGET_FILE:rimodo> -DNM=${CMAKE_NM} -DOBJDUMP=${CMAKE_OBJDUMP}
            "-DLINKED=${rimodo_front_links}" -P ${CMAKE_CURRENT_SOURCE_DIR}/dbc_front_link.cmake)
  set_tests_properties(dbc_front_end_links_no_ceres PROPERTIES LABELS integration)
endif()

set(VCAN_RUN ${CMAKE_CURRENT_SOURCE_DIR}/vcan/vcan-run)

# vcan tests: each boots its own vcan (natively or in user-mode Linux), so they run one at a time.
add_executable(socketcan_channel_vcan_test vcan/socketcan_channel_vcan_test.cc)
add_executable(notify_listener notify_listener.cc)  # systemd's end of sd_notify, for the vcan daemon test
target_link_libraries(socketcan_channel_vcan_test PRIVATE rimodo_can GTest::gtest GTest::gtest_main)
add_test(NAME vcan_socketcan_channel COMMAND ${VCAN_RUN} $<TARGET_FILE:socketcan_channel_vcan_test>)
add_test(NAME vcan_can_utils_smoke COMMAND ${VCAN_RUN} bash ${CMAKE_CURRENT_SOURCE_DIR}/vcan/vcan_smoke_test.sh)
set(vcan_tests vcan_socketcan_channel vcan_can_utils_smoke)

if(TARGET rimodo)
  add_test(NAME replay_is_bit_for_bit_repeatable_and_accurate
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/replay_test.sh $<TARGET_FILE:rimodo> ${CMAKE_CURRENT_BINARY_DIR}/replay_test)
  set_tests_properties(replay_is_bit_for_bit_repeatable_and_accurate PROPERTIES LABELS integration)
  add_test(NAME sim_writes_a_config_its_first_replay_is_right_with
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/sim_config_test.sh $<TARGET_FILE:rimodo> ${PROJECT_SOURCE_DIR}
            ${CMAKE_CURRENT_BINARY_DIR}/sim_config_test)
  set_tests_properties(sim_writes_a_config_its_first_replay_is_right_with PROPERTIES LABELS integration TIMEOUT 120)
  add_test(NAME injected_faults_reach_the_log_re_signed_and_replay
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/inject_test.sh $<TARGET_FILE:rimodo> ${CMAKE_CURRENT_BINARY_DIR}/inject_test)
  set_tests_properties(injected_faults_reach_the_log_re_signed_and_replay PROPERTIES LABELS integration TIMEOUT 60)
  add_test(NAME real_wid_drives_replay_end_to_end
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/wid_test.sh $<TARGET_FILE:rimodo> ${CMAKE_CURRENT_BINARY_DIR}/wid_test)
  set_tests_properties(real_wid_drives_replay_end_to_end PROPERTIES LABELS integration SKIP_RETURN_CODE 77)
  add_test(NAME secoc_drops_forged_wheel_frames_and_signs_the_outputs
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/secoc_replay_test.sh $<TARGET_FILE:rimodo> ${PROJECT_SOURCE_DIR}
            ${CMAKE_CURRENT_BINARY_DIR}/secoc_replay_test)
  set_tests_properties(secoc_drops_forged_wheel_frames_and_signs_the_outputs PROPERTIES LABELS integration TIMEOUT 300)
  add_test(NAME the_debian_package_installs_and_runs_from_a_scratch_root
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/package_test.sh ${CMAKE_BINARY_DIR} ${CMAKE_CURRENT_BINARY_DIR}/package_test)
  set_tests_properties(the_debian_package_installs_and_runs_from_a_scratch_root PROPERTIES LABELS integration TIMEOUT 300)
  add_test(NAME every_subcommand_exits_with_the_code_of_its_error_kind
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/exit_code_test.sh $<TARGET_FILE:rimodo> $<TARGET_FILE:rimodod>
            ${CMAKE_CURRENT_BINARY_DIR}/exit_code_test)
  set_tests_properties(every_subcommand_exits_with_the_code_of_its_error_kind PROPERTIES LABELS integration TIMEOUT 60)
  # rimodo monitor in a pseudo-terminal against a simulated log (forkpty: libutil).
  add_executable(monitor_pty_test monitor_pty_test.cc)
  target_link_libraries(monitor_pty_test PRIVATE GTest::gtest GTest::gtest_main util)
  target_compile_definitions(monitor_pty_test PRIVATE RIMODO_BINARY="$<TARGET_FILE:rimodo>"
                             RIMODO_WORK="${CMAKE_CURRENT_BINARY_DIR}/monitor_pty_test")
  add_dependencies(monitor_pty_test rimodo)
  add_test(NAME monitor_plays_a_log_in_a_pty_filters_pauses_quits_and_counts_bad_crcs
    COMMAND monitor_pty_test)
  set_tests_properties(monitor_plays_a_log_in_a_pty_filters_pauses_quits_and_counts_bad_crcs
    PROPERTIES LABELS integration TIMEOUT 120)
  add_test(NAME vcan_daemon_end_to_end
    COMMAND ${VCAN_RUN} bash ${CMAKE_CURRENT_SOURCE_DIR}/vcan/daemon_e2e_test.sh $<TARGET_FILE:rimodo>
            ${CMAKE_CURRENT_BINARY_DIR}/daemon_e2e $<TARGET_FILE:notify_listener>)
  list(APPEND vcan_tests vcan_daemon_end_to_end)
  add_test(NAME vcan_daemon_under_load_and_faults
    COMMAND ${VCAN_RUN} bash ${CMAKE_CURRENT_SOURCE_DIR}/vcan/daemon_io_test.sh $<TARGET_FILE:rimodo>
            ${CMAKE_CURRENT_BINARY_DIR}/daemon_io)
  set_tests_properties(vcan_daemon_under_load_and_faults PROPERTIES SKIP_RETURN_CODE 77)
  list(APPEND vcan_tests vcan_daemon_under_load_and_faults)
  add_test(NAME vcan_candump_compat_with_can_utils
    COMMAND ${VCAN_RUN} bash ${CMAKE_CURRENT_SOURCE_DIR}/vcan/candump_compat_test.sh $<TARGET_FILE:rimodo>
            ${CMAKE_CURRENT_BINARY_DIR}/candump_compat)
  list(APPEND vcan_tests vcan_candump_compat_with_can_utils)
  add_test(NAME vcan_secoc_drops_forged_wheel_frames
    COMMAND ${VCAN_RUN} bash ${CMAKE_CURRENT_SOURCE_DIR}/vcan/secoc_vcan_test.sh $<TARGET_FILE:rimodo> ${PROJECT_SOURCE_DIR}
            ${CMAKE_CURRENT_BINARY_DIR}/secoc_vcan)
  list(APPEND vcan_tests vcan_secoc_drops_forged_wheel_frames)
  add_test(NAME vcan_live_view_shows_the_bus_as_played
    COMMAND ${VCAN_RUN} bash ${CMAKE_CURRENT_SOURCE_DIR}/vcan/monitor_vcan_test.sh $<TARGET_FILE:rimodo>
            ${CMAKE_CURRENT_BINARY_DIR}/monitor_vcan)
  list(APPEND vcan_tests vcan_live_view_shows_the_bus_as_played)
  add_test(NAME vcan_closed_loop_three_processes
    COMMAND ${VCAN_RUN} bash ${CMAKE_CURRENT_SOURCE_DIR}/vcan/closed_loop_vcan_test.sh $<TARGET_FILE:rimodo>
            ${CMAKE_CURRENT_BINARY_DIR}/closed_loop_vcan)
  list(APPEND vcan_tests vcan_closed_loop_three_processes)
endif()
set_tests_properties(${vcan_tests} PROPERTIES LABELS vcan RESOURCE_LOCK vcan TIMEOUT 600)
add_subdirectory(bench)

# The fault matrix's safety targets (issue 16) on one seed of e2o-urban, every fault: no misleading
# speed frame or pose, no false alarm on the clean drive. The whole matrix is make bench-integrity.
add_test(NAME every_fault_on_e2o_leaves_no_misleading_frame_and_the_clean_drive_no_alarm
  COMMAND $<TARGET_FILE:integrity_bench> --faults all --scenarios e2o-urban --seeds 1 --jobs 2 --check-safety
          --work ${CMAKE_CURRENT_BINARY_DIR}/integrity_safety)
set_tests_properties(every_fault_on_e2o_leaves_no_misleading_frame_and_the_clean_drive_no_alarm
  PROPERTIES LABELS integration TIMEOUT 900 PROCESSORS 2)
