#!/usr/bin/env bash
# Makes a DEVELOPMENT certificate authority and one certificate per identity, for mutual TLS
# between ilot's services and clients (services/rpc/README.md), plus a bearer-token file.
#   scripts/dev_certs.sh DIR            # creates DIR/ca.pem, DIR/<identity>.pem/.key, tokens
# Idempotent: existing files are kept (delete DIR to start over). Not for production: a plant
# uses its own PKI; only the file names and the role SAN (urn:ilot:role:<role>) matter to ilot.
set -euo pipefail
dir=${1:?usage: dev_certs.sh DIR}
days=${ILOT_CERT_DAYS:-825}
mkdir -p "$dir"
chmod 700 "$dir"
cd "$dir"
umask 077

if [ ! -f ca.pem ]; then
  openssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -sha256 \
    -keyout ca.key -out ca.pem -days "$days" -subj "/O=ilot/CN=ilot development CA" \
    -addext "basicConstraints=critical,CA:TRUE" -addext "keyUsage=critical,keyCertSign,cRLSign" \
    2>/dev/null
fi

# identity role: every service presents a server+client certificate of role "service" (the
# safety monitor: "supervisor", the only one that may command the robot controller); people
# and external systems get client certificates of their role.
identities=(
  "lut-job service" "cspace service" "perception service" "planning service"
  "ilot-sim service" "safety-monitor supervisor" "mission service" "plc-gateway service"
  "ops ops" "mes mes" "plc plc"
)
for entry in "${identities[@]}"; do
  read -r name role <<<"$entry"
  [ -f "$name.pem" ] && continue
  openssl req -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -sha256 \
    -keyout "$name.key" -out "$name.csr" -subj "/O=ilot/OU=$role/CN=$name" 2>/dev/null
  printf '%s\n' "subjectAltName=URI:urn:ilot:role:$role,DNS:localhost,IP:127.0.0.1" \
    "extendedKeyUsage=serverAuth,clientAuth" "keyUsage=critical,digitalSignature" \
    "basicConstraints=CA:FALSE" >"$name.ext"
  openssl x509 -req -in "$name.csr" -CA ca.pem -CAkey ca.key -CAcreateserial -sha256 \
    -days "$days" -out "$name.pem" -extfile "$name.ext" 2>/dev/null
  rm -f "$name.csr" "$name.ext"
done

# Bearer tokens (for clients without a certificate, e.g. a script): one random token per role,
# the secret in token-<role>, its SHA-256 in `tokens` (the file a server is given by --tokens).
if [ ! -f tokens ]; then
  : >tokens.tmp
  echo "# role name sha256:<hex of the token>  (scripts/dev_certs.sh)" >>tokens.tmp
  for role in ops mes plc; do
    token=$(openssl rand -hex 32)
    printf '%s' "$token" >"token-$role"
    printf '%s dev-%s sha256:%s\n' "$role" "$role" \
      "$(printf '%s' "$token" | openssl dgst -sha256 -r | cut -d' ' -f1)" >>tokens.tmp
  done
  mv tokens.tmp tokens
fi
echo "dev_certs: $(cd "$OLDPWD" 2>/dev/null; realpath "$dir") (CA, ${#identities[@]} identities, tokens)"
