# Runs at install time (install(CODE) in cmake/install.cmake): writes the committed unit
# with the paths of this install. In: SQGRASP_UNIT_SOURCE, SQGRASP_BINDIR, SQGRASP_CONFDIR,
# SQGRASP_UNITDIR (each relative to the install prefix, or absolute), CMAKE_INSTALL_PREFIX
# (as --prefix gave it) and DESTDIR from the environment.
foreach(var SQGRASP_BINDIR SQGRASP_CONFDIR SQGRASP_UNITDIR)
  if(IS_ABSOLUTE "${${var}}")
    set(${var}_FULL "${${var}}")
  else()
    set(${var}_FULL "${CMAKE_INSTALL_PREFIX}/${${var}}")
  endif()
endforeach()
file(READ "${SQGRASP_UNIT_SOURCE}" unit)
string(REPLACE "/usr/bin/sqgrasp " "${SQGRASP_BINDIR_FULL}/sqgrasp " unit "${unit}")
string(REPLACE "/etc/sqgrasp/sqgrasp.yaml" "${SQGRASP_CONFDIR_FULL}/sqgrasp.yaml" unit "${unit}")
set(target "$ENV{DESTDIR}${SQGRASP_UNITDIR_FULL}/sqgrasp.service")
message(STATUS "Installing: ${target}")
file(WRITE "${target}" "${unit}")
list(APPEND CMAKE_INSTALL_MANIFEST_FILES "${target}")
