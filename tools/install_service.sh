#!/usr/bin/env bash
# Installs the autopilot as a systemd service on the robot: binary and types jar to
# /opt/autopilot, config to /etc/autopilot, unit to /etc/systemd/system. Run as root after
# `cmake --preset default && cmake --build --preset default`.
set -euo pipefail
cd "$(dirname "$0")/.."
build=build/default
install -d /opt/autopilot/bin /opt/autopilot/share /etc/autopilot
install -m 755 "$build/src/app/autopilot" /opt/autopilot/bin/autopilot
install -m 644 "$build/autopilot_msgs.jar" /opt/autopilot/share/autopilot_msgs.jar
install -m 644 README.md /opt/autopilot/README.md
[ -f /etc/autopilot/robot.toml ] || install -m 644 config/robot.toml /etc/autopilot/robot.toml
id autopilot >/dev/null 2>&1 || useradd --system --no-create-home --groups dialout autopilot
install -m 644 tools/autopilot.service /etc/systemd/system/autopilot.service
# /dev/autopilot/{lidar,mega,gnss} by USB vendor and product (docs/robot.md).
install -m 644 packaging/99-autopilot.rules /etc/udev/rules.d/99-autopilot.rules
udevadm control --reload && udevadm trigger --subsystem-match=tty || true
systemctl daemon-reload
echo "installed; check with: /opt/autopilot/bin/autopilot doctor --config /etc/autopilot/robot.toml"
echo "start with: systemctl enable --now autopilot; follow with: journalctl -u autopilot -f"
