# The daemon binary a car runs (rimodod, what deploy/ starts) carries only the daemons: it links
# neither sim/ nor the offline tools (plot, eval) nor the simulation drivers nor the monitor's curses
# (run as a test: cmake -P).
#   -DBINARY=  the rimodod executable      -DNM= the nm to list its symbols with
#   -DLINKED=  the targets in rimodod's link, transitively, ','-separated (tests/CMakeLists.txt)
# Two checks, because a static library's unused objects never reach the binary: what CMake links
# (a wrong dependency, even one nothing uses yet) and what the binary holds (code pulled in some
# other way).
cmake_minimum_required(VERSION 3.25)
set(failures 0)

# 1. The link: no library of the simulator, the tools or the simulation drivers.
string(REPLACE "," ";" linked "${LINKED}")
if(NOT "rimodo_daemon" IN_LIST linked)
  message(SEND_ERROR "rimodod's link as given (${LINKED}) lacks rimodo_daemon: the test does not see it")
  math(EXPR failures "${failures}+1")
endif()
foreach(lib rimodo_sim rimodo_tools rimodo_simulation rimodo_monitor)
  if(lib IN_LIST linked)
    message(SEND_ERROR "rimodod links ${lib} (its link: ${LINKED}); the daemon binary must not carry it")
    math(EXPR failures "${failures}+1")
  endif()
endforeach()

# 2. The symbols: nothing of namespace rimodo::sim, nor the plotter (nor librsvg, its PNG output), eval or
# the simulation commands.
execute_process(COMMAND "${NM}" -C "${BINARY}" OUTPUT_VARIABLE symbols RESULT_VARIABLE rc ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "${NM} -C ${BINARY} failed (${rc}): ${err}")
endif()
if(NOT symbols MATCHES "rimodo::service::RunDaemon")
  message(SEND_ERROR "${BINARY}: no rimodo::service::RunDaemon among its symbols: stripped, or not the daemon?")
  math(EXPR failures "${failures}+1")
endif()
string(REPLACE "\n" ";" lines "${symbols}")
set(forbidden "rimodo::sim::" "rimodo::service::WritePlot" "rimodo::service::RunPlot" "rimodo::service::RunEval"
              "rimodo::service::RunSim" "rsvg_handle_" "rimodo::service::RunMonitor" "initscr" "newterm")
set(found 0)
foreach(line IN LISTS lines)
  foreach(f IN LISTS forbidden)
    string(FIND "${line}" "${f}" pos)
    if(pos GREATER -1)
      if(found LESS 10)
        message(SEND_ERROR "${BINARY} holds ${f}...: ${line}")
      endif()
      math(EXPR found "${found}+1")
      break()
    endif()
  endforeach()
endforeach()
if(found GREATER 0)
  message(SEND_ERROR "${found} symbol(s) of the simulator, the plotter, eval or the simulation commands in ${BINARY}")
  math(EXPR failures "${failures}+1")
endif()

if(failures GREATER 0)
  message(FATAL_ERROR "the daemon binary carries more than the daemons")
endif()
message(STATUS "rimodod carries only the daemons")
