# Writes the build-info header (common/build_info.hpp reads it) at every build, in script mode:
#   cmake -DSOURCE_DIR=... -DOUTPUT=... -DVERSION=... -DBUILD_TYPE=... -DTOOLCHAIN=...
#         -DPHYSICS_FILES=a|b|... -P build_info.cmake
# The git commit (+ "-dirty") is read now, so a new commit shows without reconfiguring; the
# physics id hashes the simulation sources' content and the toolchain. configure_file() rewrites
# the header only when a value changed, so an unchanged tree rebuilds nothing.
# Without git or outside a checkout (a tarball) the commit is "unknown".

set(GRIPFARM_GIT_COMMIT "unknown")
set(GRIPFARM_GIT_DIRTY "")
find_program(GIT_EXECUTABLE git)
if(GIT_EXECUTABLE AND EXISTS "${SOURCE_DIR}/.git")
  execute_process(COMMAND "${GIT_EXECUTABLE}" -C "${SOURCE_DIR}" rev-parse HEAD
                  OUTPUT_VARIABLE commit RESULT_VARIABLE rc OUTPUT_STRIP_TRAILING_WHITESPACE
                  ERROR_QUIET)
  if(rc EQUAL 0 AND commit)
    set(GRIPFARM_GIT_COMMIT "${commit}")
    # Tracked files changed (untracked ones do not make a build dirty).
    execute_process(COMMAND "${GIT_EXECUTABLE}" -C "${SOURCE_DIR}" status --porcelain
                            --untracked-files=no
                    OUTPUT_VARIABLE changes RESULT_VARIABLE rc2 ERROR_QUIET)
    if(rc2 EQUAL 0 AND NOT changes STREQUAL "")
      set(GRIPFARM_GIT_DIRTY "-dirty")
    endif()
  endif()
endif()

# The physics id: SHA-256 over the simulation sources (path relative to the tree and content,
# in sorted order) and the toolchain line, first 16 hex digits.
set(material "${TOOLCHAIN}\n")
string(REPLACE "|" ";" files "${PHYSICS_FILES}")
list(SORT files)
foreach(f IN LISTS files)
  file(RELATIVE_PATH rel "${SOURCE_DIR}" "${f}")
  file(SHA256 "${f}" h)
  string(APPEND material "${rel} ${h}\n")
endforeach()
string(SHA256 physics "${material}")
string(SUBSTRING "${physics}" 0 16 GRIPFARM_PHYSICS_ID)

set(GRIPFARM_VERSION "${VERSION}")
set(GRIPFARM_BUILD_TYPE "${BUILD_TYPE}")
configure_file("${CMAKE_CURRENT_LIST_DIR}/build_info_values.hpp.in" "${OUTPUT}" @ONLY)
