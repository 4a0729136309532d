#!/usr/bin/env bash
# Install what the multi-host tests need: iproute2 (ip netns), util-linux (unshare), hostname,
# openssl (deploy/tls/make-certs.sh) and zenohd, the Zenoh router, at the version of
# the eclipse-zenoh in .venv (built from crates.io: about 9 minutes on 2 cores).
#
#   deploy/ci/install-multihost.sh               install everything, wait for zenohd
#   deploy/ci/install-multihost.sh --background  apt packages now, zenohd built in the
#                                                background (log: out/zenohd-build.log);
#                                                its tests skip until it is installed
# Idempotent: what is already there at the right version is kept.
set -euo pipefail
cd "$(dirname "$0")/../.."

background=0
[ "${1:-}" = "--background" ] && background=1

need=()
command -v ip >/dev/null || need+=(iproute2)
command -v unshare >/dev/null || need+=(util-linux)
command -v openssl >/dev/null || need+=(openssl)
command -v hostname >/dev/null || need+=(hostname)
if [ ${#need[@]} -gt 0 ]; then
  echo "install-multihost: apt-get install ${need[*]}"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq "${need[@]}" >/dev/null
fi

# zenohd must match the eclipse-zenoh that pip resolved for .venv, so build .venv first
py=.venv/bin/python
[ -x "$py" ] || make .venv
version=$("$py" -c "import importlib.metadata as m; print(m.version('eclipse-zenoh'))" 2>/dev/null || true)
if [ -z "$version" ]; then
  echo "install-multihost: eclipse-zenoh is not installed in .venv (make .venv first)" >&2
  exit 1
fi
if command -v zenohd >/dev/null && zenohd --version 2>/dev/null | grep -q "zenohd v$version"; then
  echo "install-multihost: zenohd $version already installed ($(command -v zenohd))"
  exit 0
fi
if ! command -v cargo >/dev/null; then
  echo "install-multihost: no cargo: zenohd is not built; its tests skip, the embedded router is tested" >&2
  exit 0
fi

build() {
  # build into a scratch root and move the binary in at the end, so a test never
  # starts a half-written zenohd
  local root
  root=$(mktemp -d)
  cargo install zenohd --locked --version "$version" --root "$root"
  install -m 755 "$root/bin/zenohd" /usr/local/bin/zenohd.new
  mv /usr/local/bin/zenohd.new /usr/local/bin/zenohd
  rm -rf "$root"
  echo "install-multihost: zenohd $version installed in /usr/local/bin"
}

if [ $background = 1 ]; then
  mkdir -p out
  (build > out/zenohd-build.log 2>&1 &)
  echo "install-multihost: building zenohd $version in the background (out/zenohd-build.log)"
else
  echo "install-multihost: building zenohd $version (cargo install, ~9 min on 2 cores)"
  start=$(date +%s)
  build
  echo "install-multihost: zenohd built in $(( $(date +%s) - start )) s"
fi
