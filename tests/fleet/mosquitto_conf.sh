#!/usr/bin/env bash
# A mosquitto configuration for the fleet tests: one TLS listener on 127.0.0.1:PORT that wants
# a client certificate from the test CA and a user name and password, no anonymous access, no
# persistence, a log file. OUTDIR is a folder made by tests/fleet/make_test_pki.sh.
#
#   tests/fleet/mosquitto_conf.sh OUTDIR PORT
#   mosquitto -c OUTDIR/mosquitto.conf          # then, e.g.:
#   mosquitto_sub -h 127.0.0.1 -p PORT --cafile OUTDIR/ca.crt --cert OUTDIR/dispatcher.crt \
#     --key OUTDIR/dispatcher.key -u dispatcher -P "$(cat OUTDIR/dispatcher.password)" -t 'uagv/#'
#
# Writes into OUTDIR:
#   mosquitto.conf                       the configuration (absolute paths)
#   passwd                               password file (mosquitto_passwd) for users robot and
#                                        dispatcher
#   robot.password dispatcher.password   their passwords, random per run, one line, mode 0600
# The broker logs to OUTDIR/mosquitto.log. The certificate is not used as the user name
# (use_identity_as_username false): every client logs in with its user name and password.
# Started as root, the broker stays root (user root) so that it can read the 0600 keys.
set -euo pipefail

if [[ $# -ne 2 || "$1" == -* ]]; then
  awk 'NR > 1 && !/^#/ { exit } NR > 1 { sub(/^# ?/, ""); print }' "$0" >&2
  exit 2
fi
if [[ ! -d "$1" ]]; then
  echo "mosquitto_conf: $1 is not a folder (run make_test_pki.sh OUTDIR first)" >&2
  exit 1
fi
out=$(cd "$1" && pwd)
port=$2
if ! [[ "$port" =~ ^[0-9]+$ ]] || ((port < 1 || port > 65535)); then
  echo "mosquitto_conf: PORT must be 1..65535, got '$port'" >&2
  exit 2
fi
for f in ca.crt broker.crt broker.key; do
  if [[ ! -f "$out/$f" ]]; then
    echo "mosquitto_conf: $out/$f missing (run make_test_pki.sh)" >&2
    exit 1
  fi
done
command -v mosquitto_passwd >/dev/null || {
  echo "mosquitto_conf: mosquitto_passwd not found (apt-get install mosquitto)" >&2
  exit 1
}
umask 077

rm -f "$out/passwd"
: >"$out/passwd"
for user in robot dispatcher; do
  password="$user-$(openssl rand -hex 12)"
  printf '%s\n' "$password" >"$out/$user.password"
  mosquitto_passwd -b "$out/passwd" "$user" "$password"
done
chmod 600 "$out/passwd" "$out/robot.password" "$out/dispatcher.password"

cat >"$out/mosquitto.conf" <<EOF
# Fleet test broker (written by tests/fleet/mosquitto_conf.sh): TLS with client certificates
# and passwords on the loopback only.
per_listener_settings false
allow_anonymous false
password_file $out/passwd
persistence false
user $(id -un)

listener $port 127.0.0.1
cafile $out/ca.crt
certfile $out/broker.crt
keyfile $out/broker.key
require_certificate true
use_identity_as_username false

log_dest file $out/mosquitto.log
log_type error
log_type warning
log_type notice
log_type information
connection_messages true
log_timestamp true
log_timestamp_format %Y-%m-%dT%H:%M:%S
EOF
chmod 600 "$out/mosquitto.conf"
echo "mosquitto_conf: $out/mosquitto.conf (127.0.0.1:$port, users robot and dispatcher)"
