#!/usr/bin/env bash
# The package installed into a fresh Debian root, booted with systemd (systemd-nspawn): apt
# installs it with its dependencies from the mirror, the service (run there with a simulated
# configuration: a drop-in runs `autopilot sim` in place of `run`, which needs the devices) goes
# active only on its READY and logs telemetry, and removing the package stops it. Needs root,
# debootstrap and systemd-container, and the mirror; the root is made once and kept in CACHE.
# Several minutes and ~1.5 GB: label `package`, not in the default set.
#
#   install_in_root.sh DEB|BUILD_DIR CACHE_DIR    (a build folder: its package is made first)
set -euo pipefail
deb=$1 cache=$2
mkdir -p "$cache"
fail() { echo "FAIL: $*"; exit 1; }
for tool in debootstrap systemd-nspawn nsenter; do
  command -v $tool >/dev/null || { echo "SKIP: no $tool (apt install debootstrap systemd-container)"; exit 77; }
done
[ "$(id -u)" = 0 ] || { echo "SKIP: needs root"; exit 77; }
if [ -d "$deb" ]; then
  cpack --config "$deb/CPackConfig.cmake" -B "$cache/package" >"$cache/cpack.log" 2>&1 ||
    { cat "$cache/cpack.log"; fail "cpack"; }
  deb=$(ls "$cache"/package/autopilot_*.deb | head -1)
fi
deb=$(realpath "$deb")
base=$cache/bookworm-systemd
if [ ! -x "$base/lib/systemd/systemd" ]; then
  rm -rf "$base.tmp"
  debootstrap --variant=minbase --include=systemd,systemd-sysv,dbus,adduser,udev,ca-certificates \
    bookworm "$base.tmp" http://deb.debian.org/debian >"$cache/debootstrap.log" 2>&1 ||
    { tail "$cache/debootstrap.log"; echo "SKIP: debootstrap failed (no mirror?)"; exit 77; }
  mv "$base.tmp" "$base"
fi
dir=$(mktemp -d)
nspawn=""
cleanup() { [ -z "$nspawn" ] || kill "$nspawn" 2>/dev/null || true; wait 2>/dev/null || true; rm -rf "$dir"; }
trap cleanup EXIT
root=$dir/root
cp -a "$base" "$root"
cp "$deb" "$root/root/"  # (the booted root mounts a tmpfs on /tmp)
# The service with a simulated configuration: the sim, logging, instead of the robot's devices.
mkdir -p "$root/etc/systemd/system/autopilot.service.d"
cat >"$root/etc/systemd/system/autopilot.service.d/sim.conf" <<'UNIT'
[Service]
ExecStart=
ExecStart=/usr/bin/autopilot sim --config /usr/share/autopilot/config/sim.toml --log /var/lib/autopilot/logs/sim.lcm --lcm-url udpm://239.255.76.67:7667?ttl=0
UNIT
mkdir -p /run/systemd/nspawn
systemd-nspawn -D "$root" --register=no --keep-unit -b --console=pipe >"$dir/boot.log" 2>&1 &
nspawn=$!
leader=""
for _ in $(seq 100); do
  leader=$(pgrep -P "$nspawn" -x systemd || true)
  [ -n "$leader" ] && break
  sleep 0.2
done
[ -n "$leader" ] || { cat "$dir/boot.log"; fail "the root did not boot"; }
in_root() { nsenter --target "$leader" --mount --uts --ipc --pid --root --wd=/ -- "$@"; }
for _ in $(seq 60); do
  state=$(in_root systemctl is-system-running 2>/dev/null || true)
  case $state in running|degraded) break ;; esac
  sleep 1
done
echo "booted: systemd $state"
in_root env DEBIAN_FRONTEND=noninteractive apt-get -q update >"$dir/apt.log" 2>&1 ||
  { tail "$dir/apt.log"; fail "apt-get update in the root"; }
start=$(date +%s)
in_root env DEBIAN_FRONTEND=noninteractive apt-get -q -y install "/root/$(basename "$deb")" \
  >>"$dir/apt.log" 2>&1 || { tail -20 "$dir/apt.log"; fail "apt install"; }
echo "apt install: $(grep -c '^Setting up' "$dir/apt.log") packages set up in $(( $(date +%s) - start )) s"
for _ in $(seq 30); do
  [ "$(in_root systemctl is-active autopilot 2>/dev/null || true)" = active ] && break
  sleep 1
done
in_root systemctl status autopilot --no-pager | head -5 || true
[ "$(in_root systemctl show -p ActiveState --value autopilot)" = active ] || fail "not active"
in_root id autopilot | grep -q dialout || fail "the service user is not in dialout"
sleep 10
size=$(in_root stat -c %s /var/lib/autopilot/logs/sim.lcm 2>/dev/null || echo 0)
[ "$size" -gt 10000 ] || fail "no telemetry logged ($size bytes)"
in_root journalctl -u autopilot --no-pager | grep -q "foxglove: ws://" ||
  in_root journalctl -u autopilot --no-pager | tail -5
echo "READY (active under systemd), $size bytes of telemetry logged in 10 s"
in_root env DEBIAN_FRONTEND=noninteractive apt-get -q -y remove autopilot >>"$dir/apt.log" 2>&1 ||
  fail "apt remove"
state=$(in_root systemctl show -p ActiveState --value autopilot 2>/dev/null || true)
pgrep -f "^/usr/bin/autopilot sim" >/dev/null && fail "the autopilot still runs after removal"
[ -f "$root/etc/autopilot/robot.toml" ] || fail "removal (not purge) dropped the conffile"
echo "removed: the service stopped (state ${state:-gone}), the conffile kept"
