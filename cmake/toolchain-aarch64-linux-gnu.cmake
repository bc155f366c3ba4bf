# Cross-compiling for the Jetson (arm64) on Debian with multiarch: Debian's aarch64-linux-gnu
# toolchain (crossbuild-essential-arm64) and the :arm64 -dev packages, in a Debian root of their
# own (tools/cross_arm64.sh). arm64 programs (lcm-gen, the tests) run under qemu-user through
# binfmt_misc, so the "emulator" is only `env`.
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)
set(CMAKE_C_COMPILER aarch64-linux-gnu-gcc)
set(CMAKE_CXX_COMPILER aarch64-linux-gnu-g++)
set(CMAKE_LIBRARY_ARCHITECTURE aarch64-linux-gnu)
set(ENV{PKG_CONFIG_LIBDIR} "/usr/lib/aarch64-linux-gnu/pkgconfig:/usr/share/pkgconfig")
set(CMAKE_CROSSCOMPILING_EMULATOR env)
set(CPACK_DEBIAN_PACKAGE_ARCHITECTURE arm64)
