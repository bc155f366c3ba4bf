#!/usr/bin/env bash
# Installs the autopilot as a systemd service on the robot from a build tree (the Debian package,
# tools/package.sh, is the other way): the binary to /opt/autopilot/bin, its config, maps, model
# and firmware to /opt/autopilot/share/autopilot (where the binary looks beside itself), the
# types jar, /etc/autopilot/robot.toml as an overlay of the installed defaults (kept if present),
# the unit to /etc/systemd/system and the udev rules. Run as root after
# `cmake --preset default && cmake --build --preset default`.
set -euo pipefail
cd "$(dirname "$0")/.."
build=build/default
share=/opt/autopilot/share/autopilot
install -d /opt/autopilot/bin "$share" /etc/autopilot
install -m 755 "$build/src/app/autopilot" /opt/autopilot/bin/autopilot
install -m 644 "$build/autopilot_msgs.jar" /opt/autopilot/share/autopilot_msgs.jar
install -m 644 README.md /opt/autopilot/README.md
rm -rf "$share/config" "$share/maps" "$share/models"
cp -r config maps "$share/"
install -d "$share/models" "$share/firmware"
install -m 644 models/enet_road.pt models/README.md "$share/models/"
[ ! -f "$build/firmware/autopilot_mega.hex" ] || install -m 644 "$build/firmware/autopilot_mega.hex" "$share/firmware/"
[ -f /etc/autopilot/robot.toml ] ||
  sed "s|/usr/share/autopilot|$share|" packaging/robot.toml >/etc/autopilot/robot.toml
id autopilot >/dev/null 2>&1 || useradd --system --no-create-home --groups dialout autopilot
install -m 644 tools/autopilot.service /etc/systemd/system/autopilot.service
# /dev/autopilot/{lidar,mega,gnss} by USB vendor and product (docs/robot.md).
install -m 644 packaging/99-autopilot.rules /etc/udev/rules.d/99-autopilot.rules
udevadm control --reload && udevadm trigger --subsystem-match=tty || true
systemctl daemon-reload
echo "installed; check with: /opt/autopilot/bin/autopilot doctor --config /etc/autopilot/robot.toml"
echo "start with: systemctl enable --now autopilot; follow with: journalctl -u autopilot -f"
