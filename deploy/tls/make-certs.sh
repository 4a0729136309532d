#!/usr/bin/env bash
# Make a private CA and one certificate per identity for Zenoh TLS links (mTLS).
#
#   deploy/tls/make-certs.sh OUT_DIR NAME[=SAN,SAN...] ...
#
# NAME becomes the certificate's common name, which the router's access control
# matches (access_control.subjects[].cert_common_names). Each SAN is an IP address
# or a DNS name the holder is reached at; the router's certificate needs the
# addresses clients connect to (verify_name_on_connect). NAME itself is always a
# DNS SAN. Existing files are kept, so re-running adds identities to the same CA.
# Private keys are written mode 0600 and never belong in git (see .gitignore).
set -euo pipefail

usage() { echo "usage: $0 OUT_DIR NAME[=SAN,SAN...] ..." >&2; exit 2; }
[ $# -ge 2 ] || usage
out=$1; shift
command -v openssl >/dev/null || { echo "$0: openssl is not installed (apt-get install openssl)" >&2; exit 1; }
days=${CERT_DAYS:-825}
mkdir -p "$out"
umask 077

if [ ! -s "$out/ca.pem" ]; then
  openssl genpkey -algorithm EC -pkeyopt ec_paramgen_curve:P-256 -out "$out/ca.key" 2>/dev/null
  openssl req -x509 -new -key "$out/ca.key" -sha256 -days "$days" -subj "/CN=sleevelink-ca" \
    -addext "basicConstraints=critical,CA:TRUE" -addext "keyUsage=critical,keyCertSign,cRLSign" \
    -out "$out/ca.pem"
  chmod 644 "$out/ca.pem"
  echo "made CA $out/ca.pem"
fi

for spec in "$@"; do
  name=${spec%%=*}
  [[ "$name" =~ ^[A-Za-z0-9_.-]+$ ]] || { echo "$0: bad identity name '$name' (letters, digits, _ . -)" >&2; exit 2; }
  sans="DNS:$name"
  if [[ "$spec" == *=* ]]; then
    IFS=, read -ra extra <<< "${spec#*=}"
    for s in "${extra[@]}"; do
      if [[ "$s" =~ ^[0-9.]+$ || "$s" == *:* ]]; then sans+=",IP:$s"; else sans+=",DNS:$s"; fi
    done
  fi
  if [ -s "$out/$name.pem" ]; then echo "kept $out/$name.pem"; continue; fi
  openssl genpkey -algorithm EC -pkeyopt ec_paramgen_curve:P-256 -out "$out/$name.key" 2>/dev/null
  openssl req -new -key "$out/$name.key" -subj "/CN=$name" -out "$out/$name.csr"
  ext=$(mktemp)
  printf 'basicConstraints=CA:FALSE\nkeyUsage=critical,digitalSignature,keyEncipherment\nextendedKeyUsage=serverAuth,clientAuth\nsubjectAltName=%s\n' "$sans" > "$ext"
  openssl x509 -req -in "$out/$name.csr" -CA "$out/ca.pem" -CAkey "$out/ca.key" -CAcreateserial \
    -days "$days" -sha256 -extfile "$ext" -out "$out/$name.pem" 2>/dev/null
  rm -f "$ext" "$out/$name.csr"
  chmod 644 "$out/$name.pem"
  echo "made $out/$name.pem ($sans)"
done
