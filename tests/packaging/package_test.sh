#!/usr/bin/env bash
# The Debian package of this build (CPack): its dependencies come from the binary's shared
# libraries (dpkg-shlibdeps), its config is a conffile, its unit and udev rules are in place, and
# the installed binary finds its config, map and model beside itself from any folder (extracted
# to a scratch root: version, a short sim, doctor's config line, segmentation's default model).
#
#   package_test.sh BUILD_DIR SOURCE_DIR
set -euo pipefail
build=$1 src=$2
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
fail() { echo "FAIL: $*"; exit 1; }
cpack --config "$build/CPackConfig.cmake" -B "$dir/out" >"$dir/cpack.log" 2>&1 ||
  { cat "$dir/cpack.log"; fail "cpack"; }
arch=$(dpkg --print-architecture)
version=$(sed -n 's/^project(autopilot VERSION \([0-9.]*\).*/\1/p' "$src/CMakeLists.txt")
deb="$dir/out/autopilot_${version}_${arch}.deb"
[ -f "$deb" ] || fail "no $deb: $(ls "$dir/out")"
echo "$(basename "$deb"): $(du -h "$deb" | cut -f1)"
dpkg-deb -f "$deb" Package Version Architecture Installed-Size
depends=$(dpkg-deb -f "$deb" Depends)
for lib in libc6 libstdc++6 libtorch liblcm libmrpt-core libopencv-core libpcl-common liboctomap \
           libompl libgeographiclib libsystemd0 adduser; do
  grep -q "$lib" <<<"$depends" || fail "Depends lacks $lib: $depends"
done
echo "Depends: $(tr ',' '\n' <<<"$depends" | wc -l) packages, from dpkg-shlibdeps"
dpkg-deb --ctrl-tarfile "$deb" | tar -xO ./conffiles | grep -qx /etc/autopilot/robot.toml ||
  fail "/etc/autopilot/robot.toml is not a conffile"
for script in postinst prerm postrm; do
  dpkg-deb --ctrl-tarfile "$deb" | tar -t | grep -qx "./$script" || fail "no $script"
done
dpkg-deb -x "$deb" "$dir/root"
root=$dir/root
for f in usr/bin/autopilot usr/share/autopilot/config/robot.toml usr/share/autopilot/config/sim.toml \
         usr/share/autopilot/maps/campus/site.toml usr/share/autopilot/models/enet_road.pt \
         usr/share/java/autopilot_msgs.jar lib/systemd/system/autopilot.service \
         lib/udev/rules.d/99-autopilot.rules etc/autopilot/robot.toml; do
  [ -e "$root/$f" ] || fail "the package lacks /$f"
done
grep -q "^ExecStart=/usr/bin/autopilot run --config /etc/autopilot/robot.toml" \
  "$root/lib/systemd/system/autopilot.service" || fail "the unit does not run /usr/bin/autopilot"
! file "$root/usr/bin/autopilot" | grep -q "with debug_info" || fail "the binary is not stripped"
# From a folder with nothing of the project in it.
cd "$dir"
bin=$root/usr/bin/autopilot
[ "$("$bin" --version)" = "autopilot $version" ] || fail "--version: $("$bin" --version)"
"$bin" sim --duration 3 --speed 0 --lcm-url "" --foxglove-port -1 >"$dir/sim.out" 2>&1 ||
  { cat "$dir/sim.out"; fail "the installed sim"; }
"$bin" doctor --timeout 0.1 >"$dir/doctor.out" || true
grep -q "^ok  *config  *$root/usr/share/autopilot/config/robot.toml parses" "$dir/doctor.out" ||
  { cat "$dir/doctor.out"; fail "doctor's default config"; }
grep -q "^ok  *map .*loads" "$dir/doctor.out" || { cat "$dir/doctor.out"; fail "doctor's map"; }
# The conffile overlays the packaged defaults (its absolute path moved into the scratch root).
sed "s|/usr/share/autopilot|$root/usr/share/autopilot|" "$root/etc/autopilot/robot.toml" >"$dir/robot.toml"
"$bin" config --values "$dir/robot.toml" >"$dir/config.out" 2>&1 ||
  { cat "$dir/config.out"; fail "the conffile"; }
grep -q "$root/usr/share/autopilot/maps/campus/site.toml" "$dir/config.out" ||
  { grep -n "settings" "$dir/config.out"; fail "the conffile's site"; }
echo "the installed binary: --version, sim, doctor and the conffile work from $dir"
