# The rimodo front end (service/cli/front_main.cc), which runs decode, dbc check and encode itself,
# carries only dbc/ and can/: not the estimator's Ceres stack (Ceres, glog, gflags, SuiteSparse,
# BLAS/LAPACK), systemd, curses or the libraries above can/, whose 41 shared libraries cost every
# start ~18 ms of CPU (issue 20). Run as a test: cmake -P.
#   -DBINARY=  the rimodo executable      -DNM= the nm to list its symbols with   -DOBJDUMP= objdump
#   -DLINKED=  the targets in its link, transitively, ','-separated (tests/CMakeLists.txt)
# Three checks: what CMake links, what the binary asks the dynamic loader for (its DT_NEEDED), and
# what it holds (code pulled in some other way).
cmake_minimum_required(VERSION 3.25)
set(failures 0)

# 1. The link: rimodo_dbc_tools, and no library above it.
string(REPLACE "," ";" linked "${LINKED}")
if(NOT "rimodo_dbc_tools" IN_LIST linked)
  message(SEND_ERROR "rimodo's link as given (${LINKED}) lacks rimodo_dbc_tools: the test does not see it")
  math(EXPR failures "${failures}+1")
endif()
foreach(lib rimodo_estimator rimodo_messages rimodo_node rimodo_daemon rimodo_tools rimodo_sim rimodo_simulation
            rimodo_monitor rimodo_control Ceres::ceres ceres glog::glog)
  if(lib IN_LIST linked)
    message(SEND_ERROR "rimodo links ${lib} (its link: ${LINKED}); the DBC commands' binary must not carry it")
    math(EXPR failures "${failures}+1")
  endif()
endforeach()

# 2. The shared libraries it needs: none of the solver stack's, systemd's or curses'.
execute_process(COMMAND "${OBJDUMP}" -p "${BINARY}" OUTPUT_VARIABLE headers RESULT_VARIABLE rc ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "${OBJDUMP} -p ${BINARY} failed (${rc}): ${err}")
endif()
string(REGEX MATCHALL "NEEDED +[^\n]+" needed "${headers}")
if(NOT needed)
  message(SEND_ERROR "${BINARY}: no NEEDED entry at all: not a dynamically linked binary?")
  math(EXPR failures "${failures}+1")
endif()
foreach(entry IN LISTS needed)
  if(entry MATCHES "ceres|glog|gflags|cholmod|spqr|cxsparse|suitesparse|lapack|blas|atlas|gfortran|metis|systemd|ncurses|tinfo|GeographicLib|spdlog|toml")
    message(SEND_ERROR "${BINARY} needs ${entry}: the DBC commands' binary must not load it")
    math(EXPR failures "${failures}+1")
  endif()
endforeach()

# 3. The symbols: the DBC commands, and nothing of Ceres or the estimator.
execute_process(COMMAND "${NM}" -C "${BINARY}" OUTPUT_VARIABLE symbols RESULT_VARIABLE rc ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "${NM} -C ${BINARY} failed (${rc}): ${err}")
endif()
if(NOT symbols MATCHES "rimodo::service::RunDbcCheck")
  message(SEND_ERROR "${BINARY}: no rimodo::service::RunDbcCheck among its symbols: stripped, or not the front end?")
  math(EXPR failures "${failures}+1")
endif()
string(REPLACE "\n" ";" lines "${symbols}")
set(found 0)
foreach(line IN LISTS lines)
  if(line MATCHES "ceres::|google::|rimodo::estimator::|rimodo::sim::|rimodo::service::RunDaemon|rimodo::service::RunReplay")
    if(found LESS 10)
      message(SEND_ERROR "${BINARY} holds: ${line}")
    endif()
    math(EXPR found "${found}+1")
  endif()
endforeach()
if(found GREATER 0)
  message(SEND_ERROR "${found} symbol(s) of Ceres, glog, the estimator, the simulator or the daemons in ${BINARY}")
  math(EXPR failures "${failures}+1")
endif()

if(failures GREATER 0)
  message(FATAL_ERROR "the DBC commands' binary carries more than dbc/ and can/")
endif()
list(LENGTH needed n)
message(STATUS "rimodo (the front end) needs ${n} shared libraries and carries only dbc/ and can/")
