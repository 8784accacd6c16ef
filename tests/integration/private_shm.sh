#!/usr/bin/env bash
# private_shm.sh COMMAND...: runs COMMAND with a /dev/shm of its own (a tmpfs in a mount namespace
# of its own; needs root and unshare), so that a test's check of what is left in /dev/shm sees its
# own processes' files only, and tests running beside it neither disturb it nor see its files.
# Without root COMMAND runs as it is (CTest then runs the test alone: tests/CMakeLists.txt).
if [ "$(id -u)" = 0 ] && unshare --mount --propagation private true 2> /dev/null; then
  exec unshare --mount --propagation private sh -c \
    'mount -t tmpfs -o size=2g,mode=1777 foresight-test-shm /dev/shm && exec "$@"' sh "$@"
fi
exec "$@"
