# Install rules and the Debian package (CPack DEB): `make package` builds build/rimodo_VERSION_ARCH.deb.
#   /usr/bin/rimodo, /usr/bin/rimodod           the tools and the daemons' binary
#   /usr/bin/rimodo-full                        every subcommand: /usr/bin/rimodo, a small front end that
#                                               runs decode, dbc and encode itself, execs it for the rest
#   /lib/systemd/system/*.service               the units (Debian 12's unit path for packages)
#   /etc/rimodo/*.toml                          example configs, conffiles (kept on upgrade if edited)
#   /usr/libexec/rimodo/can-link-setup.sh       the CAN link script rimodo-can@.service runs
#   /usr/share/rimodo/networkd/                 systemd-networkd .network/.netdev examples for CAN
#   /usr/share/man/man1/rimodo{,d,-full}.1.gz   man pages from --help (help2man)
#   /usr/share/bash-completion/completions/     completion for rimodo and rimodod
include(GNUInstallDirs)

set(DEPLOY ${PROJECT_SOURCE_DIR}/deploy)
install(TARGETS rimodo rimodo-full rimodod RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(FILES ${DEPLOY}/rimodo.service ${DEPLOY}/rimodo-control.service ${DEPLOY}/rimodo-can@.service
        DESTINATION /lib/systemd/system)
install(FILES ${DEPLOY}/rimodo.toml ${DEPLOY}/rimodo-control.toml DESTINATION ${CMAKE_INSTALL_FULL_SYSCONFDIR}/rimodo)
install(PROGRAMS ${DEPLOY}/can-link-setup.sh DESTINATION ${CMAKE_INSTALL_LIBEXECDIR}/rimodo)
install(DIRECTORY ${DEPLOY}/networkd/ DESTINATION ${CMAKE_INSTALL_DATADIR}/rimodo/networkd)
install(FILES ${DEPLOY}/bash-completion/rimodo DESTINATION ${CMAKE_INSTALL_DATADIR}/bash-completion/completions)
install(FILES ${DEPLOY}/bash-completion/rimodo DESTINATION ${CMAKE_INSTALL_DATADIR}/bash-completion/completions
        RENAME rimodod)
install(FILES ${DEPLOY}/debian/copyright DESTINATION ${CMAKE_INSTALL_DOCDIR})

# Man pages from each binary's --help and --version, and the changelog, gzipped as Debian wants
# (-n: no name or time stamp in the gzip header, so the package is reproducible).
find_program(HELP2MAN help2man)
find_program(GZIP gzip REQUIRED)
set(MAN_DIR ${CMAKE_BINARY_DIR}/man)
set(MAN_PAGES "")
if(HELP2MAN)
  foreach(prog rimodo rimodo-full rimodod)
    if(prog STREQUAL "rimodo")
      set(what "wheel-rim IMU odometry: the daemons, the simulator and the offline tools")
    elseif(prog STREQUAL "rimodo-full")
      set(what "every rimodo subcommand in one binary: what rimodo runs for all but decode, dbc and encode")
    else()
      set(what "the rimodo daemons a car runs (run, control)")
    endif()
    add_custom_command(OUTPUT ${MAN_DIR}/${prog}.1.gz
      COMMAND ${CMAKE_COMMAND} -E make_directory ${MAN_DIR}
      COMMAND ${HELP2MAN} --no-info --section=1 --name=${what} --output=${MAN_DIR}/${prog}.1 $<TARGET_FILE:${prog}>
      COMMAND ${GZIP} -9nf ${MAN_DIR}/${prog}.1
      DEPENDS ${prog} VERBATIM)
    list(APPEND MAN_PAGES ${MAN_DIR}/${prog}.1.gz)
  endforeach()
endif()
add_custom_command(OUTPUT ${MAN_DIR}/changelog.gz
  COMMAND ${CMAKE_COMMAND} -E make_directory ${MAN_DIR}
  COMMAND ${GZIP} -9nc ${DEPLOY}/debian/changelog > ${MAN_DIR}/changelog.gz
  DEPENDS ${DEPLOY}/debian/changelog)
# Not in `all`: help2man is a packaging tool (make package installs it with the rest of the deps).
add_custom_target(package_docs DEPENDS ${MAN_PAGES} ${MAN_DIR}/changelog.gz)
install(FILES ${MAN_PAGES} DESTINATION ${CMAKE_INSTALL_MANDIR}/man1 OPTIONAL)
install(FILES ${MAN_DIR}/changelog.gz DESTINATION ${CMAKE_INSTALL_DOCDIR} OPTIONAL)

set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME rimodo)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_CONTACT "rimodo maintainers <maintainers@users.noreply.github.com>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "wheel-rim IMU odometry for drive-by-wire vehicles")
set(CPACK_PACKAGE_DESCRIPTION "rimodo removes the gyro bias of wheel-rim-mounted IMUs, filters the
wheel rates, merges them with the car's coarse CAN speedometer, dead-reckons
the pose and fuses GPS and compass in a fixed-lag factor graph. It publishes
speed and pose with their std and E2E protection on SocketCAN for cruise and
trajectory controllers.

The package holds the daemons (rimodod, as systemd units) and the rimodo tool
(replay, simulation, evaluation, DBC and candump tools; rimodo runs the DBC
and candump tools itself and rimodo-full, which it execs, for the rest).")
set(CPACK_DEBIAN_PACKAGE_SECTION misc)
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)           # Depends: from dpkg-shlibdeps
set(CPACK_DEBIAN_PACKAGE_RECOMMENDS "can-utils, iproute2, librsvg2-2")  # librsvg2-2: plot -o X.png (dlopen)
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)
set(CPACK_STRIP_FILES ON)
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA ${DEPLOY}/debian/conffiles)
include(CPack)
