# A fleet whose every free value is hostile, for the run-hosts.sh tests (source it after
# fleet_lib.sh): hostile_root makes `evil` (`$(...)`, backquotes, `;`, quotes and spaces), the
# checkout `root` named with it (the build a symlink "build $evil" inside), the fleet config
# `cfg` ("fleet $evil.json", relative to root) and the run directory `run_dir`; ours and
# find_actor find this test's processes (their working directory is its root: other tests may
# run beside it); actor_env reads the hostile variable from the actor found.
hostile_root() {  # hostile_root BUILD_DIR SOURCE_DIR
  evil='$(touch PWNED1); `touch PWNED2`; touch PWNED3 '"'"'q'"'"' "d" sp  ace'
  root="$work/root $evil"
  mkdir -p "$root"
  ln -s "$1" "$root/build $evil"
  cfg="fleet $evil.json"
  python3 - "$2/tests/data/fleet_test.json" "$root/$cfg" << 'PY'
import json, sys
c = json.load(open(sys.argv[1]))
c["learner"]["checkpoint_dir"] = "checkpoints"
json.dump(c, open(sys.argv[2], "w"))
PY
  run_dir="$work/run $evil"
}
ours() { local p; for p in $(pgrep -f "$1"); do [ "$(readlink "/proc/$p/cwd")" = "$root" ] && echo "$p"; done; }
actor_pid=""
find_actor() { actor_pid=$(ours "foresight-actor --config fleet" | head -1); [ -n "$actor_pid" ]; }
actor_env() {  # the FORESIGHT_HOSTILE value of the actor found, or nothing
  [ -n "$actor_pid" ] && tr '\0' '\n' < "/proc/$actor_pid/environ" 2> /dev/null | sed -n 's/^FORESIGHT_HOSTILE=//p'
}
learner_trained() {  # the learner's stats in the run directory show AV steps received
  python3 -c "import json, sys; sys.exit(0 if json.load(open(sys.argv[1]))['env_steps'] > 0 else 1)" \
    "$run_dir/hosts/lh/learner_stats.json"
}
