#!/usr/bin/env bash
# The arm64 (Jetson) package, cross-compiled on an amd64 Debian 12 machine, and the unit tests
# run under qemu-user. As root: a Debian 12 root of its own (debootstrap, kept in ROOT: its
# :arm64 -dev packages cannot share a system with the amd64 ones the main build uses) with
# Debian's aarch64 cross toolchain and the arm64 libraries (multiarch); qemu-user-static
# registered in binfmt_misc, so arm64 maintainer scripts, lcm-gen, javac and the tests run
# emulated; then cmake with cmake/toolchain-aarch64-linux-gnu.cmake, the build, `ctest -L unit`
# and cpack. Too slow for CI's budget (~1 GB of packages; the build on 2 cores); run by hand.
#
#   tools/cross_arm64.sh [ROOT]     -> ROOT/build/autopilot_<version>_arm64.deb
set -euo pipefail
cd "$(dirname "$0")/.."
root=${1:-/var/tmp/autopilot-arm64-root}
[ "$(id -u)" = 0 ] || { echo "cross_arm64: run as root"; exit 2; }
export DEBIAN_FRONTEND=noninteractive
for p in debootstrap qemu-user-static binfmt-support; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "ok installed" || apt-get install -y -q "$p"
done
[ -e /proc/sys/fs/binfmt_misc/register ] || mount -t binfmt_misc binfmt_misc /proc/sys/fs/binfmt_misc
update-binfmts --enable qemu-aarch64 2>/dev/null || true
grep -q enabled /proc/sys/fs/binfmt_misc/qemu-aarch64 || { echo "cross_arm64: no qemu-aarch64 binfmt"; exit 2; }

packages=(
  crossbuild-essential-arm64 cmake ninja-build pkg-config ccache git
  libeigen3-dev libopencv-dev:arm64 libpcl-dev:arm64 libompl-dev:arm64
  libmrpt-maps-dev:arm64 libmrpt-slam-dev:arm64 libmrpt-obs-dev:arm64 libmrpt-poses-dev:arm64
  libceres-dev:arm64 liboctomap-dev:arm64 libtorch-dev:arm64 libopenni2-dev:arm64
  liblcm-dev:arm64 libglib2.0-dev:arm64
  libgtest-dev libgmock-dev:arm64 libbenchmark-dev:arm64
  libosmium2-dev libgeographiclib-dev:arm64 libboost-dev:arm64 libjsoncpp-dev:arm64
  libzstd-dev:arm64 zlib1g-dev:arm64 libwebsocketpp-dev libasio-dev libssl-dev:arm64
  libtomlplusplus-dev:arm64 libcli11-dev libyaml-cpp-dev:arm64 libsystemd-dev:arm64
  libsimavr-dev:arm64 libelf-dev:arm64 file dpkg-dev
  liblcm-java:arm64 libbz2-dev:arm64 libexpat1-dev:arm64 liblz4-dev:arm64
  gcc-avr avr-libc binutils-avr
)
[ -x "$root/bin/sh" ] || debootstrap --variant=minbase bookworm "$root" http://deb.debian.org/debian
# Java's and others' maintainer scripts want /proc; the tests want /dev.
for fs in proc sys dev; do  # dev with its devpts: the serial tests open ptys
  mountpoint -q "$root/$fs" || mount --rbind "/$fs" "$root/$fs"
done
trap 'for fs in dev sys proc; do umount -R "$root/$fs" 2>/dev/null || true; done' EXIT
if [ ! -x "$root/usr/bin/aarch64-linux-gnu-g++" ]; then
  chroot "$root" dpkg --add-architecture arm64
  chroot "$root" apt-get -q update
  chroot "$root" apt-get install -y -q --no-install-recommends "${packages[@]}"
fi
rm -rf "$root/src" && mkdir -p "$root/src"
git archive HEAD | tar -x -C "$root/src"
chroot "$root" /bin/sh -c '
  set -e
  export CCACHE_DIR=/ccache
  cmake -S /src -B /build -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_TOOLCHAIN_FILE=/src/cmake/toolchain-aarch64-linux-gnu.cmake \
    -DAUTOPILOT_BUILD_BENCHMARKS=OFF -DCMAKE_C_COMPILER_LAUNCHER=ccache \
    -DCMAKE_CXX_COMPILER_LAUNCHER=ccache
  cmake --build /build -j 2
  start=$(date +%s)
  ctest --test-dir /build -L unit -j 2 --output-on-failure | tail -5
  echo "unit tests under qemu-user: $(( $(date +%s) - start )) s"
  cd /build && cpack -G DEB
  dpkg-deb -I /build/autopilot_*_arm64.deb | sed -n "/Architecture/p;/Depends/p"
'
ls -l "$root"/build/autopilot_*_arm64.deb
