#!/usr/bin/env bash
# The Debian packages the suite needs outside the virtualenv:
#   libosmesa6 — OSMesa, MuJoCo's off-screen rendering (importing and simulating MuJoCo needs no GL)
#   chromium   — the headless browser of the leaderboard page test
#   g++        — the C++ compiler torch.compile (inductor) needs for the swarm evaluation's compiled
#                kernels (without one they run eagerly, with a warning) and that builds the fused
#                native evaluation kernel (benchmarks/native; without one obs_path auto uses dense)
# Run by `make venv` (so by `make bench` and `make test`) and by .ci/run. As root with apt-get, the
# missing ones are installed; otherwise the exact install command is printed and set-up continues
# (the tests needing them are then skipped with that reason) — except under CI=true, where a
# package that could not be installed is an error.
set -u
PACKAGES="libosmesa6 chromium g++"
ci=false
[ "${CI:-}" = true ] && ci=true

if ! command -v dpkg-query >/dev/null 2>&1 || ! command -v apt-get >/dev/null 2>&1; then
  echo "sysdeps: no dpkg/apt-get here; install OSMesa (or EGL), Chromium and a C++ compiler with your package manager" >&2
  $ci && exit 1
  exit 0
fi

need=""
for p in $PACKAGES; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || need="$need $p"
done
[ -z "$need" ] && exit 0

if [ "$(id -u)" = 0 ]; then
  echo "sysdeps: installing$need (apt-get)"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq || echo "sysdeps: apt-get update failed; trying the cached package lists" >&2
  if apt-get install -y -qq$need >/dev/null; then
    exit 0
  fi
  echo "sysdeps: apt-get install -y$need failed" >&2
fi
echo "sysdeps: missing Debian packages:$need. Install them with:" >&2
echo "    sudo apt-get install -y$need" >&2
if $ci; then
  echo "sysdeps: they are required under CI=true" >&2
  exit 1
fi
echo "sysdeps: continuing; the tests that need them will be skipped" >&2
exit 0
