# crdbrd_warnings(target): the project's warning set, on every target we build.
function(crdbrd_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor
                                           -Wno-unused-parameter)
endfunction()

# crdbrd_library(NAME SOURCES...): library crdbrd_NAME with alias crdbrd::NAME,
# public headers in NAME/include, private ones in NAME/src.
function(crdbrd_library name)
  add_library(crdbrd_${name} STATIC ${ARGN})
  add_library(crdbrd::${name} ALIAS crdbrd_${name})
  target_include_directories(crdbrd_${name}
    PUBLIC  ${CMAKE_CURRENT_SOURCE_DIR}/include
    PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
  crdbrd_warnings(crdbrd_${name})
endfunction()

# crdbrd_test(NAME SOURCES... LIBS ... [FIXTURES name]): a GoogleTest binary registered with
# CTest; FIXTURES names a CTest fixture every one of its tests requires.
function(crdbrd_test name)
  cmake_parse_arguments(T "" "FIXTURES" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main)
  crdbrd_warnings(${name})
  # Built-in fallbacks for the environment CTest sets (the variables win when set), so a test
  # binary run by hand finds the meshes and the program too.
  target_compile_definitions(${name} PRIVATE CRDBRD_TEST_DATA_DEFAULT="${CRDBRD_TEST_DATA}"
                                             CRDBRD_BIN_DEFAULT="$<TARGET_FILE:crdbrd>")
  add_dependencies(${name} crdbrd)
  set(extra "")
  if(T_FIXTURES)
    set(extra FIXTURES_REQUIRED ${T_FIXTURES})
  endif()
  # One variable per property: gtest_discover_tests loses an escaped ';' inside ENVIRONMENT, and
  # with it every property after it (the fixture, CRDBRD_BIN) — silently.
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
    PROPERTIES ${extra} ENVIRONMENT "CRDBRD_TEST_DATA=${CRDBRD_TEST_DATA}"
               ENVIRONMENT_MODIFICATION "CRDBRD_BIN=set:$<TARGET_FILE:crdbrd>")
endfunction()

# crdbrd_embed_web(TARGET t OUTPUT name.cpp HEADER h NAMESPACE ns VARIABLE v COUNT c WHAT text
#                  FILES source served_at media_type [source served_at media_type ...]):
# embeds the files in target t at build time (cmake/embed_web.cmake writes name.cpp into the
# build folder: `const crdbrd::http::WebFile v[]` and `const std::size_t c` in ns, declared by
# the header h); rebuilt when a file changes.
function(crdbrd_embed_web)
  cmake_parse_arguments(E "" "TARGET;OUTPUT;HEADER;NAMESPACE;VARIABLE;COUNT;WHAT" "FILES" ${ARGN})
  list(LENGTH E_FILES n)
  math(EXPR rest "${n} % 3")
  if(n EQUAL 0 OR NOT rest EQUAL 0)
    message(FATAL_ERROR "crdbrd_embed_web: FILES takes triples: source served_at media_type")
  endif()
  set(manifest "")
  set(sources "")
  math(EXPR last "${n} - 1")
  foreach(i RANGE 0 ${last} 3)
    math(EXPR j "${i} + 1")
    math(EXPR k "${i} + 2")
    list(GET E_FILES ${i} src)
    list(GET E_FILES ${j} path)
    list(GET E_FILES ${k} type)
    string(APPEND manifest "${src}|${path}|${type}\n")
    list(APPEND sources ${src})
  endforeach()
  set(out ${CMAKE_CURRENT_BINARY_DIR}/${E_OUTPUT})
  set(list_file ${out}.files)
  file(GENERATE OUTPUT ${list_file} CONTENT "${manifest}")
  add_custom_command(
    OUTPUT ${out}
    COMMAND ${CMAKE_COMMAND} -DMANIFEST=${list_file} -DOUT=${out} -DHEADER=${E_HEADER} -DNAMESPACE=${E_NAMESPACE}
            -DVARIABLE=${E_VARIABLE} -DCOUNT=${E_COUNT} -DWHAT=${E_WHAT} -P ${PROJECT_SOURCE_DIR}/cmake/embed_web.cmake
    DEPENDS ${sources} ${list_file} ${PROJECT_SOURCE_DIR}/cmake/embed_web.cmake
    COMMENT "Embedding ${E_WHAT}"
    VERBATIM)
  target_sources(${E_TARGET} PRIVATE ${out})
endfunction()
