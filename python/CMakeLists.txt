# The Python package `jamfam` (docs/python.md): the compiled module _jamfam (pybind11 from
# Debian's pybind11-dev) and the pure-Python layer, assembled in build/python/jamfam/ so that
# PYTHONPATH=build/python makes `import jamfam` work without installing.
set(JAMFAM_PY_DIR ${CMAKE_BINARY_DIR}/python/jamfam)

pybind11_add_module(_jamfam MODULE src/module.cpp)
target_link_libraries(_jamfam PRIVATE jamfam_core jamfam_families)
target_compile_options(_jamfam PRIVATE -Wall -Wextra)
set_target_properties(_jamfam PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${JAMFAM_PY_DIR})

# The pure-Python files are copied next to the module at build time (a changed file is copied
# again), so the build directory always holds one consistent package.
file(GLOB JAMFAM_PY_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/jamfam/*.py)
set(JAMFAM_PY_COPIES)
foreach(src ${JAMFAM_PY_SOURCES})
  get_filename_component(name ${src} NAME)
  add_custom_command(OUTPUT ${JAMFAM_PY_DIR}/${name} COMMAND ${CMAKE_COMMAND} -E copy_if_different ${src}
                     ${JAMFAM_PY_DIR}/${name} DEPENDS ${src})
  list(APPEND JAMFAM_PY_COPIES ${JAMFAM_PY_DIR}/${name})
endforeach()
add_custom_target(jamfam_python ALL DEPENDS ${JAMFAM_PY_COPIES} _jamfam)

# `cmake --install build` puts the package where the interpreter it was built for finds it:
# <prefix>/lib/python3.X/dist-packages (Debian's /usr/bin/python3 searches
# /usr/local/lib/python3.X/dist-packages, the default prefix /usr/local).
set(JAMFAM_PYTHON_INSTALL_DIR "lib/python${Python_VERSION_MAJOR}.${Python_VERSION_MINOR}/dist-packages"
    CACHE STRING "Where `cmake --install` puts the jamfam Python package, relative to the prefix")
install(TARGETS _jamfam LIBRARY DESTINATION ${JAMFAM_PYTHON_INSTALL_DIR}/jamfam)
install(FILES ${JAMFAM_PY_SOURCES} DESTINATION ${JAMFAM_PYTHON_INSTALL_DIR}/jamfam)

if(JAMFAM_BUILD_TESTS)
  # pytest (python3-pytest) against the package in the build tree and the CLI next to it.
  add_test(NAME python COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/tests)
  set_tests_properties(python PROPERTIES LABELS python
                       ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;JAMFAM_CLI=$<TARGET_FILE:jamfam>;PYTHONDONTWRITEBYTECODE=1")
  add_test(NAME python_install COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tests/install_test.sh ${CMAKE_BINARY_DIR}
                                       ${Python_EXECUTABLE} ${JAMFAM_PYTHON_INSTALL_DIR})
  set_tests_properties(python_install PROPERTIES LABELS python ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1")
endif()
