#!/usr/bin/env bash
# private_shm.sh MODE COMMAND...: runs COMMAND for a test that checks what it leaves in /dev/shm.
# The decision is made once, when the build is configured (tests/CMakeLists.txt), and passed as MODE:
#   --own:    COMMAND gets a /dev/shm of its own (a tmpfs in a mount namespace of its own; needs root
#             and unshare), so that its check sees its own processes' files only and the tests
#             beside it neither disturb it nor see its files; CTest runs it beside other tests.
#             If it cannot have one now (the tests run as another user than the configure did),
#             it fails, naming why, instead of running unisolated beside the others.
#   --shared: COMMAND runs on the host's /dev/shm as it is; CTest runs the test alone (RUN_SERIAL).
mode=${1:-}
shift
case $mode in
  --own)
    if [ "$(id -u)" != 0 ] || ! unshare --mount --propagation private true 2> /dev/null; then
      echo "private_shm: this build was configured to give the test its own /dev/shm (configure ran as root with" \
           "unshare), but uid $(id -u) cannot have one now: reconfigure the build as this user, and the test runs alone" >&2
      exit 1
    fi
    exec unshare --mount --propagation private sh -c \
      'mount -t tmpfs -o size=2g,mode=1777 foresight-test-shm /dev/shm && exec "$@"' sh "$@" ;;
  --shared) exec "$@" ;;
  *) echo "private_shm: usage: private_shm.sh --own|--shared COMMAND..." >&2; exit 2 ;;
esac
