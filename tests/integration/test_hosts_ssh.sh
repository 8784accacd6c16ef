#!/usr/bin/env bash
# deploy/run-hosts.sh over real ssh, as users launch fleets: two hosts (network namespaces,
# tests/integration/netns_lib.sh) each with an OpenSSH server of its own (Debian openssh-server;
# host keys and a client key made here, a known_hosts file, no passwords), the launcher in a third
# namespace reaching them through FORESIGHT_SSH_CONFIG. The hosts file's root, build, config and
# run-directory paths and an env value hold `$(...)`, backquotes, `;`, quotes and spaces: the fleet
# runs to its end, nothing they spell is executed on any host, the env value reaches the remote
# actor byte for byte, and nothing is left running. Root only (skipped, code 77, otherwise, or
# without sshd).
# Usage: test_hosts_ssh.sh BUILD_DIR SOURCE_DIR
set -uo pipefail
BUILD=$(cd "$1" && pwd)
SRC=$(cd "$2" && pwd)
[ -x /usr/sbin/sshd ] && command -v ssh > /dev/null && command -v ssh-keygen > /dev/null ||
  { echo "SKIP: no OpenSSH server or client (Debian openssh-server, openssh-client)"; exit 77; }
# shellcheck source=fleet_lib.sh
source "$SRC/tests/integration/fleet_lib.sh"
# shellcheck source=netns_lib.sh
source "$SRC/tests/integration/netns_lib.sh"
# shellcheck source=hostile_lib.sh
source "$SRC/tests/integration/hostile_lib.sh"
made_run_sshd=""
[ -d /run/sshd ] || { mkdir -p /run/sshd && made_run_sshd=1; }  # sshd's privilege-separation directory
trap '[ -z "$made_run_sshd" ] || rmdir /run/sshd 2> /dev/null; cleanup' EXIT
netns_init
netns_add_host lh 10.77.0.1
netns_add_host a1 10.77.0.2
netns_add_host ln 10.77.0.9  # the launcher's machine
cd "$work"

echo "== an sshd on each host, keys made here"
mkdir -p ssh && chmod 700 ssh
ssh-keygen -q -t ed25519 -N "" -f ssh/host -C foresight-test-host
ssh-keygen -q -t ed25519 -N "" -f ssh/id -C foresight-test-client
cp ssh/id.pub ssh/authorized_keys
cat > ssh/sshd_config << EOF
Port 2222
HostKey $work/ssh/host
AuthorizedKeysFile $work/ssh/authorized_keys
PermitRootLogin prohibit-password
PasswordAuthentication no
KbdInteractiveAuthentication no
UsePAM no
StrictModes no
PidFile none
LogLevel ERROR
EOF
{
  for h in lh:10.77.0.1 a1:10.77.0.2; do
    printf 'Host %s\n  HostName %s\n' "${h%%:*}" "${h#*:}"
  done
  printf 'Host *\n  Port 2222\n  User root\n  IdentityFile %s\n  IdentitiesOnly yes\n' "$work/ssh/id"
  printf '  UserKnownHostsFile %s\n  StrictHostKeyChecking yes\n  LogLevel ERROR\n' "$work/ssh/known_hosts"
} > ssh/config
for a in 10.77.0.1 10.77.0.2; do echo "[$a]:2222 $(cut -d' ' -f1,2 ssh/host.pub)"; done > ssh/known_hosts
for h in lh a1; do
  ip netns exec "${NETNS_PREFIX}$h" /usr/sbin/sshd -D -e -f "$work/ssh/sshd_config" -o "ListenAddress=$(netns_addr "$h")" \
    > "sshd_$h.log" 2>&1 &
  pids+=("$!")
done
reach() { ip netns exec "${NETNS_PREFIX}ln" ssh -F "$work/ssh/config" -o BatchMode=yes -o ConnectTimeout=2 "$1" true 2> /dev/null; }
for h in lh a1; do check "ssh from the launcher to $h, key only, host key known" wait_for 15 reach "$h"; done

echo "== a fleet whose every free value is hostile, started over ssh"
hostile_root "$BUILD" "$SRC"
run_dir="$work/run $evil"
python3 - "$work/hosts.json" "$root" "$cfg" "$evil" "$FORESIGHT_DOMAIN" << 'PY'
import json, sys
out, root, cfg, evil, domain = sys.argv[1:]
json.dump({"transport": "ssh", "root": root, "build": "build " + evil, "config": cfg, "domain": int(domain),
           "env": {"FORESIGHT_HOSTILE": evil},
           "hosts": [{"name": "lh", "address": "10.77.0.1", "ssh": "lh", "learner": True, "discovery": True},
                     {"name": "a1", "address": "10.77.0.2", "ssh": "a1", "actors": 1}]},
          open(out, "w"), indent=1)
PY
ip netns exec "${NETNS_PREFIX}ln" env FORESIGHT_SSH_CONFIG="$work/ssh/config" \
  bash "$SRC/deploy/run-hosts.sh" "$work/hosts.json" --duration 8 --run-dir "$run_dir" > hosts.log 2>&1 &
launcher=$!
pids+=("$launcher")
wait_for 40 find_actor
got=$(actor_env)
check "the env value reached the actor on a1 byte for byte, over ssh" test "$got" = "$evil"
check "... which runs in host a1's network namespace" \
  sh -c "[ -n '$actor_pid' ] && [ \"\$(ip netns identify $actor_pid)\" = '${NETNS_PREFIX}a1' ]"
wait "$launcher"; rc=$?
check "the fleet ran to its end (run-hosts exit $rc)" test "$rc" = 0
check "the learner on lh trained from a1's steps" learner_trained
check "nothing the values spelled was executed" sh -c "! find '$work' '$SRC' / -maxdepth 3 -name 'PWNED*' 2> /dev/null | grep -q ."
left() { [ -z "$(ours "foresight-(learner|actor) --config fleet")$(ours "fast-discovery-server -i 0 -l 10.77.0.1")" ]; }
check "no fleet process is left on any host" wait_for 10 left
[ "$failed" = 0 ] || { tail -20 hosts.log; tail -5 sshd_*.log; }
echo "hosts over ssh: $passed passed, $failed failed"
[ "$failed" = 0 ]
