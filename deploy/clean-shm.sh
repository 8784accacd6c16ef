#!/usr/bin/env bash
# Removes the shared-memory files Fast DDS leaves in /dev/shm when a process is killed.
#   bash deploy/clean-shm.sh --domain D   what a launcher runs after its fleet on DDS domain D:
#       segments of dead processes (`fastdds shm clean`, which checks each segment's owner), the
#       port files of domain D's ports (7400 + 250 D ... + 249) and data-sharing segments, each
#       only if no live process has it open (fuser): another fleet's files, on another domain or
#       in use, are left alone
#   bash deploy/clean-shm.sh              the same over every domain's port files (run it by hand
#       when no Foresight process is running on this host)
set -u
DOMAIN=""
case ${1:-} in
  --domain)
    DOMAIN=${2:-}
    [[ $DOMAIN =~ ^[0-9]+$ ]] && [ "$DOMAIN" -le 232 ] || { echo "clean-shm: --domain takes a DDS domain id 0-232" >&2; exit 2; } ;;
  "") ;;
  *) echo "clean-shm: usage: clean-shm.sh [--domain D]" >&2; exit 2 ;;
esac
fastdds shm clean > /dev/null 2>&1 || true
in_use() { command -v fuser > /dev/null 2>&1 && fuser -s "$1" 2> /dev/null; }
if ! command -v fuser > /dev/null 2>&1; then
  echo "clean-shm: no fuser (Debian psmisc): only segments of dead processes removed" >&2
  exit 0
fi
for f in /dev/shm/fastrtps_port* /dev/shm/sem.fastrtps_port*; do
  [ -e "$f" ] || continue
  if [ -n "$DOMAIN" ]; then
    port=$(basename "$f" | sed -nE 's/^(sem\.)?fastrtps_port([0-9]+).*/\2/p')
    [ -n "$port" ] || continue
    lo=$((7400 + 250 * DOMAIN))
    [ "$port" -ge "$lo" ] && [ "$port" -lt $((lo + 250)) ] || continue
  fi
  in_use "$f" && continue  # keep what a live process still has open
  rm -f "$f"
done
for f in /dev/shm/fast_datasharing_*; do
  [ -e "$f" ] || continue
  in_use "$f" && continue
  rm -f "$f"
done
