# Checks the layering rules of DEVELOPERS.md on the sources (run as a test: cmake -P).
cmake_minimum_required(VERSION 3.25)
#  - dbc/, estimator/, control/ include no Boost.Asio and no socket or CAN headers;
#  - estimator/ and control/ include nothing from dbc/, can/, sim/, service/;
#  - dbc/ includes nothing from can/, estimator/, control/, sim/, service/;
#  - estimator/ and control/ never read the wall clock (time comes from measurements);
#  - estimator/ and sim/ hold no threads, locks or atomics: whoever runs them owns the thread
#    (the localizer's solver thread is service/daemon/solver_worker.h).
# (The daemon binary's link, without sim/, the plotter and eval, is checked by daemon_link.cmake.)
set(forbidden_io "boost/asio" "sys/socket.h" "linux/can" "net/if.h" "sys/ioctl.h")
set(forbidden_clock "system_clock" "steady_clock" "gettimeofday" "clock_gettime" "time(nullptr)")
set(forbidden_threads
  "<thread>" "<mutex>" "<shared_mutex>" "<condition_variable>" "<atomic>" "<future>" "<semaphore>" "<latch>"
  "<barrier>" "<stop_token>" "pthread.h"
  "std::thread" "std::jthread" "std::this_thread" "std::mutex" "std::recursive_mutex" "std::timed_mutex"
  "std::shared_mutex" "std::condition_variable" "std::atomic" "std::future" "std::shared_future" "std::promise"
  "std::async" "std::packaged_task" "std::lock_guard" "std::unique_lock" "std::scoped_lock" "std::shared_lock"
  "pthread_")
# What each folder must not include or use: one list per folder (a list of "folder|a;b" rules would
# be split at every ';', checking only each folder's first pattern).
set(forbidden_dbc ${forbidden_io} "can/" "estimator/" "control/" "sim/" "service/")
set(forbidden_estimator ${forbidden_io} "dbc/" "can/" "control/" "sim/" "service/" ${forbidden_clock} ${forbidden_threads})
set(forbidden_control ${forbidden_io} "dbc/" "can/" "sim/" "service/" ${forbidden_clock})
set(forbidden_sim ${forbidden_threads})
set(violations 0)
foreach(folder dbc estimator control sim)
  file(GLOB_RECURSE sources "${SOURCE_DIR}/${folder}/*.h" "${SOURCE_DIR}/${folder}/*.cc")
  foreach(src IN LISTS sources)
    # The whole file as one string, searched with regexes: a CMake list of its lines would be cut
    # wrongly at a line with an unbalanced '[' (every "(a, b]" in a comment), hiding what follows.
    file(READ "${src}" content)
    string(PREPEND content "\n")
    # Comment lines never count (the use rules: "steady_clock" may be explained, not called).
    string(REGEX REPLACE "\n[ \t]*//[^\n]*" "\n" code "${content}")
    foreach(pattern IN LISTS forbidden_${folder})
      string(REGEX REPLACE "([][+.*()^$?|\\{}])" "\\\\\\1" escaped "${pattern}")
      if(pattern MATCHES "^<")
        # a standard header: #include <thread>
        set(regex "\n[ \t]*#[ \t]*include[ \t]*${escaped}[^\n]*")
        set(why "${folder}/ must not include ${pattern}: no threads there, whoever runs it owns the thread")
      elseif(pattern MATCHES "/$" OR pattern MATCHES "\\.h$" OR pattern MATCHES "^boost" OR pattern MATCHES "^linux")
        # an include rule
        set(regex "\n[ \t]*#[ \t]*include[ \t]*[<\"]${escaped}[^\n]*")
        set(why "${folder}/ must not include ${pattern}")
      else()
        set(regex "\n[^\n]*${escaped}[^\n]*")
        if(pattern IN_LIST forbidden_threads)
          set(why "no threads, locks or atomics in ${folder}/: whoever runs it owns the thread")
        else()
          set(why "time in ${folder}/ comes from measurements only")
        endif()
      endif()
      string(REGEX MATCH "${regex}" hit "${code}")
      if(hit)
        string(STRIP "${hit}" hit)
        message(SEND_ERROR "${src}: '${hit}' breaks the layering (uses ${pattern}): ${why}")
        math(EXPR violations "${violations}+1")
      endif()
    endforeach()
  endforeach()
endforeach()
if(violations GREATER 0)
  message(FATAL_ERROR "${violations} layering violation(s)")
endif()
message(STATUS "layering rules hold")
