# Every third-party dependency of crdbrd is found here, and only here.
# All of them are Debian 12 packages installed by scripts/setup.sh; nothing is downloaded.
find_package(Threads REQUIRED)
find_package(CGAL 5.5 REQUIRED)            # libcgal-dev (header-only, uses GMP/MPFR)
find_package(Boost 1.74 REQUIRED)          # libboost-dev
find_package(nlohmann_json 3.11 REQUIRED)  # nlohmann-json3-dev
find_package(CLI11 2.1 REQUIRED)           # libcli11-dev
find_package(PkgConfig REQUIRED)
pkg_check_modules(POLYCLIPPING REQUIRED IMPORTED_TARGET polyclipping)  # libpolyclipping-dev (Clipper 6.4)
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo)               # libcairo2-dev (PDF, PNG)
pkg_check_modules(DXFLIB REQUIRED IMPORTED_TARGET dxflib)             # libdxflib-dev
pkg_check_modules(LIBXML2 REQUIRED IMPORTED_TARGET libxml-2.0)        # libxml2-dev (remnant SVGs)
pkg_check_modules(SERIALPORT REQUIRED IMPORTED_TARGET libserialport)  # libserialport-dev (port listing)
pkg_check_modules(LIBUSB REQUIRED IMPORTED_TARGET libusb-1.0)         # libusb-1.0-0-dev (USB cutters)
pkg_check_modules(SQLITE3 REQUIRED IMPORTED_TARGET sqlite3)           # libsqlite3-dev (the station's job store)
# lib3mf-dev (3MF input; 1.8, C interface). Its .pc file asks for -lzip, whose dev link Debian does
# not install with it; lib3MF.so itself links libzip, so the library alone is enough.
find_path(LIB3MF_INCLUDE_DIR Model/COM/NMR_DLLInterfaces.h PATH_SUFFIXES lib3mf REQUIRED)
find_library(LIB3MF_LIBRARY NAMES 3MF REQUIRED)
add_library(crdbrd_lib3mf INTERFACE IMPORTED)
set_target_properties(crdbrd_lib3mf PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${LIB3MF_INCLUDE_DIR}"
                                               INTERFACE_LINK_LIBRARIES "${LIB3MF_LIBRARY}")
if(CRDBRD_BUILD_TESTS)
  find_package(GTest REQUIRED)             # libgtest-dev
endif()
if(CRDBRD_BUILD_BENCH)
  find_package(benchmark REQUIRED)         # libbenchmark-dev
endif()
