# What `cmake --install` puts where (included from the top CMakeLists.txt).
#
#   bin/sqgrasp, bin/sqgrasp-drive-sim
#   <sysconfdir>/sqgrasp/sqgrasp.yaml          the default configuration (/etc with prefix /usr)
#   <SQGRASP_SYSTEMD_UNITDIR>/sqgrasp.service  config/sqgrasp.service with the installed paths
#   lib/libsqgrasp_{base,core,perception,fit,grasp,pipeline}.a and include/sqgrasp/<layer>/
#   lib/cmake/sqgrasp/                         find_package(sqgrasp): sqgrasp::pipeline, ...
#   lib/pkgconfig/sqgrasp.pc                   pkg-config --cflags --libs sqgrasp
#   share/doc/sqgrasp/                         README.md, LICENSE
#
# The libraries are the perception-to-grasp core (Eigen only): what another program needs
# to run the Pipeline on its own frames. Everything installed is relocatable with
# `cmake --install build --prefix DIR`, the unit included (its paths are written at install
# time).
include(CMakePackageConfigHelpers)

# Debian keeps the configuration in /etc for prefix /usr (GNUInstallDirs' special case);
# any other prefix keeps it under the prefix (so that --prefix relocates it).
if(CMAKE_INSTALL_FULL_SYSCONFDIR STREQUAL "/etc")
  set(SQGRASP_INSTALL_CONFDIR "/etc/sqgrasp")
else()
  set(SQGRASP_INSTALL_CONFDIR "${CMAKE_INSTALL_SYSCONFDIR}/sqgrasp")
endif()
# systemd reads units from /usr/local/lib/systemd/system and /lib/systemd/system
# (= /usr/lib/systemd/system on Debian 12).
set(SQGRASP_SYSTEMD_UNITDIR "lib/systemd/system" CACHE STRING
  "Where the unit goes (relative to the prefix, or absolute)")

install(TARGETS sqgrasp sqgrasp-drive-sim RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(FILES config/sqgrasp.yaml DESTINATION ${SQGRASP_INSTALL_CONFDIR})
install(FILES README.md LICENSE DESTINATION ${CMAKE_INSTALL_DOCDIR})

# The unit: the committed config/sqgrasp.service names /usr/bin/sqgrasp and
# /etc/sqgrasp/sqgrasp.yaml; the installed copy names where this install put them.
install(CODE "
  set(SQGRASP_UNIT_SOURCE \"${PROJECT_SOURCE_DIR}/config/sqgrasp.service\")
  set(SQGRASP_BINDIR \"${CMAKE_INSTALL_BINDIR}\")
  set(SQGRASP_CONFDIR \"${SQGRASP_INSTALL_CONFDIR}\")
  set(SQGRASP_UNITDIR \"${SQGRASP_SYSTEMD_UNITDIR}\")
  include(\"${PROJECT_SOURCE_DIR}/cmake/install_unit.cmake\")
")

set(_sqgrasp_libs base core perception fit grasp pipeline)
foreach(lib IN LISTS _sqgrasp_libs)
  set_target_properties(sqgrasp_${lib} PROPERTIES EXPORT_NAME ${lib})
  install(DIRECTORY include/sqgrasp/${lib} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/sqgrasp)
endforeach()
list(TRANSFORM _sqgrasp_libs PREPEND sqgrasp_ OUTPUT_VARIABLE _sqgrasp_lib_targets)
install(TARGETS ${_sqgrasp_lib_targets} EXPORT sqgrasp-targets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})

set(SQGRASP_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/sqgrasp)
install(EXPORT sqgrasp-targets NAMESPACE sqgrasp:: DESTINATION ${SQGRASP_CMAKEDIR})
configure_package_config_file(cmake/sqgrasp-config.cmake.in
  ${PROJECT_BINARY_DIR}/sqgrasp-config.cmake INSTALL_DESTINATION ${SQGRASP_CMAKEDIR})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/sqgrasp-config-version.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/sqgrasp-config.cmake
  ${PROJECT_BINARY_DIR}/sqgrasp-config-version.cmake DESTINATION ${SQGRASP_CMAKEDIR})

# pkg-config: the prefix relative to the .pc file's own folder, so the tree can move.
file(RELATIVE_PATH SQGRASP_PC_PREFIX_FROM_PCFILEDIR
  "/prefix/${CMAKE_INSTALL_LIBDIR}/pkgconfig" "/prefix")
string(REGEX REPLACE "/$" "" SQGRASP_PC_PREFIX_FROM_PCFILEDIR "${SQGRASP_PC_PREFIX_FROM_PCFILEDIR}")
# Link order: each library before those it uses.
set(SQGRASP_PC_LIBS "-lsqgrasp_pipeline -lsqgrasp_perception -lsqgrasp_grasp -lsqgrasp_fit")
string(APPEND SQGRASP_PC_LIBS " -lsqgrasp_core -lsqgrasp_base")
configure_file(cmake/sqgrasp.pc.in ${PROJECT_BINARY_DIR}/sqgrasp.pc @ONLY)
install(FILES ${PROJECT_BINARY_DIR}/sqgrasp.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)

# Programs built against the installed tree compile as C++20, as the headers need.
set_property(TARGET sqgrasp_base APPEND PROPERTY INTERFACE_COMPILE_FEATURES cxx_std_20)
