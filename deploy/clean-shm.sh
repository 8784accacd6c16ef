#!/usr/bin/env bash
# Removes the shared-memory files Fast DDS leaves in /dev/shm: segments of killed processes
# (`fastdds shm clean`) and the per-port files of domains no process uses any more. Run it when
# no Foresight process is running on this host.
set -u
fastdds shm clean > /dev/null 2>&1 || true
for f in /dev/shm/fastrtps_port* /dev/shm/sem.fastrtps_port* /dev/shm/fast_datasharing_*; do
  [ -e "$f" ] || continue
  # keep what a live process still has open
  if command -v fuser > /dev/null 2>&1 && fuser -s "$f" 2> /dev/null; then continue; fi
  rm -f "$f"
done
