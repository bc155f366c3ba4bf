#!/usr/bin/env bash
# Opens lcm-spy with the autopilot's types jar, so that every channel is decoded.
#   tools/lcm-spy.sh [LCM URL]        (default: the config's loopback URL)
# Debian's own lcm-spy script cannot be used for this: it fixes its class path (ignoring
# CLASSPATH) and passes -Xincgc, which Java 17 refuses. Installs the GUI Java runtime and
# jchart2d (lcm-spy's plots) on first use.
set -euo pipefail
cd "$(dirname "$0")/.."
url="${1:-udpm://239.255.76.67:7667?ttl=0}"

need=()
for p in default-jre libjchart2d-java liblcm-java; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || need+=("$p")
done
if [ ${#need[@]} -gt 0 ]; then
  sudo_cmd=()
  [ "$(id -u)" -eq 0 ] || sudo_cmd=(sudo)
  DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${need[@]}"
fi

jar=build/default/autopilot_msgs.jar
[ -f "$jar" ] || { cmake --preset default >/dev/null && cmake --build --preset default --target autopilot_msgs_jar; }
exec java -Djava.net.preferIPv4Stack=true -Xmx256m \
  -cp "/usr/share/java/lcm.jar:/usr/share/java/jchart2d.jar:$jar" lcm.spy.Spy --lcm-url="$url"
