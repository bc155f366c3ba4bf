#!/usr/bin/env bash
# Installs exactly the Debian 12 packages the build and the tests use. Idempotent and
# non-interactive: packages already present are skipped, so a second run does nothing.
set -euo pipefail

packages=(
  # toolchain
  build-essential cmake ninja-build ccache pkg-config
  # the design's libraries
  libeigen3-dev libopencv-dev libpcl-dev libompl-dev libmrpt-dev libceres-dev
  liboctomap-dev libtorch-dev
  # OpenBLAS for the BLAS the alternatives system hands out (libtorch's convolutions call it):
  # the ATLAS that libceres-dev pulls in runs its untuned generic kernels, ~2x slower here.
  # Serial: the pilot sizes its own threads (camera.segmentation_threads).
  libopenblas0-serial
  # the depth camera (OpenNI2; the colour camera is V4L2 through OpenCV)
  libopenni2-dev
  # LCM: library, lcm-gen / lcm-logplayer, Java runtime for lcm-spy and the types jar
  liblcm-dev liblcm-bin liblcm-java libglib2.0-dev default-jdk-headless
  # tests and benchmarks
  libgtest-dev libgmock-dev libbenchmark-dev
  # maps (OSM files) and geodesy
  libosmium2-dev libgeographiclib-dev
  # the router's R-tree (boost::geometry); JSON (MCAP export, reports) and MCAP's chunk
  # compression; the MCAP test's Python reader goes in a venv
  libboost-dev libjsoncpp-dev libzstd-dev zlib1g-dev python3-venv
  # the Foxglove WebSocket server (websocketpp on standalone asio); the delivery page's map
  # (Leaflet) and its test browser
  libwebsocketpp-dev libasio-dev libjs-leaflet chromium-headless-shell
  # the Mega firmware (avr-libc) and its hardware-in-the-loop tests in simavr
  gcc-avr binutils-avr avr-libc simavr libsimavr-dev libelf-dev
  # HMAC of authenticated operator commands
  libssl-dev
  # libFuzzer targets of the parsers
  clang libclang-rt-14-dev
  # strict config (TOML) and the command line; map_server's YAML (lidar maps)
  libtomlplusplus-dev libcli11-dev libyaml-cpp-dev
  # systemd notify for the robot service
  libsystemd-dev
  # the proving ground: missions fanned out by GNU parallel, the report's picture
  parallel python3-matplotlib
  # the fleet link (VDA 5050 over MQTT), its broker in tests, the reference dispatcher and the
  # schema check of the wire
  libmosquitto-dev mosquitto python3-paho-mqtt python3-jsonschema
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install_deps: all ${#packages[@]} packages present"
  exit 0
fi

sudo_cmd=()
[ "$(id -u)" -eq 0 ] || sudo_cmd=(sudo)
echo "install_deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
"${sudo_cmd[@]}" apt-get update -qq
"${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
echo "install_deps: done"
