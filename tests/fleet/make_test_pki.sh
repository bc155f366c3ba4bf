#!/usr/bin/env bash
# Test PKI for the fleet (VDA 5050 over MQTT) tests: a throwaway CA and the certificates a TLS
# broker on the loopback, the robots and the dispatcher present, plus an unrelated second CA for
# the "untrusted CA" cases. For tests only: nothing here is protected by a passphrase.
#
#   tests/fleet/make_test_pki.sh OUTDIR [DAYS]
#
# Writes into OUTDIR (created if missing; existing files of these names are replaced):
#   ca.crt ca.key                  the test CA (CN "Autopilot Fleet Test CA")
#   broker.crt broker.key          server certificate, CN 127.0.0.1, SAN IP:127.0.0.1,
#                                  DNS:localhost, extendedKeyUsage serverAuth, signed by ca
#   robot.crt robot.key            client certificate (CN robot, clientAuth) for the robots
#   dispatcher.crt dispatcher.key  client certificate (CN dispatcher, clientAuth)
#   other-ca.crt other-ca.key      a second CA that signed nothing of the above
#   untrusted.crt untrusted.key    a client certificate (CN robot) signed by other-ca
# Keys are EC P-256, mode 0600; certificates 0644, valid DAYS days (default 30).
# tests/fleet/mosquitto_conf.sh turns OUTDIR into a broker configuration.
set -euo pipefail

if [[ $# -lt 1 || $# -gt 2 || "$1" == -* ]]; then
  awk 'NR > 1 && !/^#/ { exit } NR > 1 { sub(/^# ?/, ""); print }' "$0" >&2
  exit 2
fi
out=$1
days=${2:-30}
command -v openssl >/dev/null || { echo "make_test_pki: openssl not found" >&2; exit 1; }
mkdir -p "$out"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
umask 077

key() {  # key FILE
  openssl genpkey -algorithm EC -pkeyopt ec_paramgen_curve:P-256 -out "$1" 2>/dev/null
  chmod 600 "$1"
}

ca() {  # ca NAME CN
  key "$out/$1.key"
  openssl req -new -x509 -sha256 -days "$days" -key "$out/$1.key" -out "$out/$1.crt" \
    -subj "/O=Autopilot Test/CN=$2" \
    -addext "basicConstraints=critical,CA:TRUE,pathlen:0" \
    -addext "keyUsage=critical,keyCertSign,cRLSign" \
    -addext "subjectKeyIdentifier=hash"
  chmod 644 "$out/$1.crt"
}

leaf() {  # leaf NAME CN ISSUER EXTENSIONS...
  local name=$1 cn=$2 issuer=$3
  shift 3
  key "$out/$name.key"
  openssl req -new -sha256 -key "$out/$name.key" -subj "/O=Autopilot Test/CN=$cn" \
    -out "$tmp/$name.csr"
  {
    echo "basicConstraints=critical,CA:FALSE"
    echo "subjectKeyIdentifier=hash"
    echo "authorityKeyIdentifier=keyid"
    printf '%s\n' "$@"
  } >"$tmp/$name.ext"
  openssl x509 -req -sha256 -days "$days" -in "$tmp/$name.csr" \
    -CA "$out/$issuer.crt" -CAkey "$out/$issuer.key" \
    -set_serial "0x$(openssl rand -hex 16)" -extfile "$tmp/$name.ext" \
    -out "$out/$name.crt" 2>/dev/null
  chmod 644 "$out/$name.crt"
}

server_ext=("keyUsage=critical,digitalSignature" "extendedKeyUsage=serverAuth"
  "subjectAltName=IP:127.0.0.1,DNS:localhost")
client_ext=("keyUsage=critical,digitalSignature" "extendedKeyUsage=clientAuth")

ca ca "Autopilot Fleet Test CA"
leaf broker 127.0.0.1 ca "${server_ext[@]}"
leaf robot robot ca "${client_ext[@]}"
leaf dispatcher dispatcher ca "${client_ext[@]}"
ca other-ca "Unrelated Test CA"
leaf untrusted robot other-ca "${client_ext[@]}"

for name in broker robot dispatcher; do
  openssl verify -CAfile "$out/ca.crt" "$out/$name.crt" >/dev/null
done
openssl verify -CAfile "$out/other-ca.crt" "$out/untrusted.crt" >/dev/null
echo "make_test_pki: CA, broker, robot, dispatcher, other-ca, untrusted in $out"
