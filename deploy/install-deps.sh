#!/usr/bin/env bash
# Installs every Debian package Foresight needs to build, test and run. Idempotent: packages that
# are already present are skipped by apt-get, and apt-get update runs only when something is missing.
set -euo pipefail

PACKAGES=(
  build-essential cmake pkg-config git
  libeigen3-dev            # linear algebra (GP, geometry)
  libopencv-dev            # VelocityMap rendering, videos
  libsuitesparse-dev       # sparse Cholesky for block-diagonal GP fits
  liblbfgspp-dev           # bounded L-BFGS (LBFGS++, header-only) for the GP hyperparameter fits
  nlohmann-json3-dev       # JSON config and fixtures
  libyaml-cpp-dev          # YAML config
  libcli11-dev             # command-line parsing (common/base/include/foresight/common/cli.hpp)
  libgtest-dev libgmock-dev libbenchmark-dev
  libfastrtps-dev fastddsgen fastdds-tools default-jre-headless   # DDS transport, IDL generation
  libtorch-dev libopenblas0-pthread                                # networks; OpenBLAS or BLAS is ~50x slower
  libxxhash-dev            # XXH3-64 checksums (weight blobs, chunks, checkpoints)
  libhdf5-dev              # dataset files
  python3                  # test and launcher scripts (JSON checks, progress lines)
  python3-sklearn python3-numpy   # predictor.gp_sklearn_compare: GP-indirect against scikit-learn
  psmisc                   # fuser: deploy/clean-shm.sh keeps /dev/shm files still in use
  openssl                  # deploy/security/make-security.sh: the fleet's CA, identities, signed documents
  iproute2 nftables util-linux   # fleets across hosts: ip netns, veth, tc; loss where tc netem is missing; unshare
  libcpp-httplib-dev       # foresight-monitor --prometheus-port: the /metrics endpoint (cpp-httplib)
  prometheus curl          # promtool and curl: the monitor_prometheus test checks and scrapes /metrics
  openssh-server openssh-client   # hosts_ssh: run-hosts.sh over real ssh, an sshd per test namespace
  libjs-chart.js           # foresight-monitor --http-port: the page's charts (Chart.js, served by the monitor)
  chromium fonts-dejavu-core      # monitor_page: the page in headless Chromium (DevTools protocol), with a font
)

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#PACKAGES[@]} packages present"
  exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
echo "install-deps: installing ${missing[*]}"
$SUDO apt-get update -q
# no service is started by a package's install (sshd, prometheus): the tests start what they need,
# in namespaces of their own
guard=""
if [ ! -e /usr/sbin/policy-rc.d ]; then
  printf '#!/bin/sh\nexit 101\n' | $SUDO tee /usr/sbin/policy-rc.d > /dev/null && $SUDO chmod +x /usr/sbin/policy-rc.d && guard=1
fi
rc=0
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}" || rc=$?
[ -z "$guard" ] || $SUDO rm -f /usr/sbin/policy-rc.d
[ "$rc" = 0 ] || exit "$rc"
echo "install-deps: done"
