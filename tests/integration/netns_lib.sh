# Hosts that are really apart, on this machine (source it; root only): network namespaces joined
# by veth links to one bridge, each with its own address, its own /dev/shm (a tmpfs of its own,
# bind-mounted over /dev/shm in every process started on it, so Fast DDS cannot take shared
# memory between hosts) and its own host name. There is no default route and no multicast route:
# nothing can leave the machine, and multicast discovery finds nobody (the discovery server is
# the way in). Everything made here (namespaces, links, mounts, processes) is removed at exit,
# also when the test fails; namespaces left by a test that was killed are removed at the next start.
#
#   netns_init                       the switch (a bridge in namespace ${NETNS_PREFIX}sw)
#   netns_add_host NAME ADDRESS      a host: namespace ${NETNS_PREFIX}NAME, eth0 = ADDRESS/24
#   netns_run NAME COMMAND...        runs COMMAND on host NAME (exec: $! is the command's pid)
#   netns_link NAME up|down          plugs / unplugs the host's cable (the switch side of its veth)
#   netns_impair NAME MS PERCENT     delay and loss on the host's link (tc netem, or nftables loss)
#   netns_bytes NAME rx|tx           bytes through the host's eth0
# The caller's cleanup must call netns_cleanup (fleet_lib.sh's cleanup does when it is sourced first).
NETNS_PREFIX="fsn$$"
NETNS_SUBNET=10.77.0
netns_hosts=()
netns_mounts=()

netns_require() {
  if [ "$(id -u)" -ne 0 ] || ! command -v ip > /dev/null || ! command -v unshare > /dev/null; then
    echo "SKIP: network namespaces need root, ip (iproute2) and unshare"
    exit 77
  fi
}

netns_reap_stale() {  # namespaces of earlier runs whose test process is gone
  local ns pid
  for ns in $(ip netns list 2> /dev/null | awk '{print $1}' | grep -E '^fsn[0-9]+' || true); do
    pid=$(echo "$ns" | sed -E 's/^fsn([0-9]+).*/\1/')
    if ! kill -0 "$pid" 2> /dev/null; then
      ip netns pids "$ns" 2> /dev/null | xargs -r kill -9 2> /dev/null
      ip netns delete "$ns" 2> /dev/null
    fi
  done
}

netns_init() {
  netns_require
  netns_reap_stale
  ip netns add "${NETNS_PREFIX}sw"
  ip -n "${NETNS_PREFIX}sw" link add br0 type bridge
  ip -n "${NETNS_PREFIX}sw" link set br0 up
}

netns_add_host() {  # netns_add_host NAME ADDRESS
  local name=$1 addr=$2 ns="${NETNS_PREFIX}$1" i=${#netns_hosts[@]}
  ip netns add "$ns"
  ip link add "${NETNS_PREFIX}h$i" type veth peer name "${NETNS_PREFIX}s$i"
  ip link set "${NETNS_PREFIX}h$i" netns "$ns"
  ip -n "$ns" link set "${NETNS_PREFIX}h$i" name eth0
  ip link set "${NETNS_PREFIX}s$i" netns "${NETNS_PREFIX}sw"
  ip -n "${NETNS_PREFIX}sw" link set "${NETNS_PREFIX}s$i" name "v-$name" master br0 up
  ip -n "$ns" addr add "$addr/24" dev eth0
  ip -n "$ns" link set eth0 up
  ip -n "$ns" link set lo up
  mkdir -p "$work/netns-shm/$name"
  mount -t tmpfs -o size=512m,mode=1777 "fs-shm-$name" "$work/netns-shm/$name"
  netns_mounts+=("$work/netns-shm/$name")
  netns_hosts+=("$name")
  eval "netns_addr_$name=$addr"
}

netns_addr() { eval "echo \$netns_addr_$1"; }

netns_run() {  # netns_run NAME COMMAND...
  local name=$1
  shift
  exec ip netns exec "${NETNS_PREFIX}$name" unshare --mount --uts sh -c \
    'mount --bind "$1" /dev/shm && hostname "$2" && shift 2 && exec "$@"' sh "$work/netns-shm/$name" "$name" "$@"
}

netns_link() { ip -n "${NETNS_PREFIX}sw" link set "v-$1" "$2"; }

netns_impair() {  # netns_impair NAME DELAY_MS LOSS_PERCENT: both directions of the host's link (0 0: off)
  # tc netem where the kernel has it (sch_netem); else the loss alone with nftables (numgen random),
  # and the delay is reported as not emulated. Prints what it applied.
  local name=$1 delay=$2 loss=$3 ns="${NETNS_PREFIX}$1"
  ip netns exec "$ns" tc qdisc del dev eth0 root 2> /dev/null
  ip netns exec "${NETNS_PREFIX}sw" tc qdisc del dev "v-$name" root 2> /dev/null
  ip netns exec "$ns" nft delete table inet foresight_impair 2> /dev/null
  [ "$delay" = 0 ] && [ "$loss" = 0 ] && return 0
  if ip netns exec "$ns" tc qdisc add dev eth0 root netem delay "${delay}ms" loss "${loss}%" 2> /dev/null &&
    ip netns exec "${NETNS_PREFIX}sw" tc qdisc add dev "v-$name" root netem delay "${delay}ms" loss "${loss}%"; then
    netns_impaired="tc netem: ${delay} ms delay and ${loss} % loss each way"
  elif command -v nft > /dev/null; then
    local per_mille
    per_mille=$(awk -v l="$loss" 'BEGIN {printf "%d", l * 10}')
    ip netns exec "$ns" nft -f - << NFT
table inet foresight_impair {
  chain out { type filter hook output priority 0; numgen random mod 1000 < $per_mille drop; }
  chain in { type filter hook input priority 0; numgen random mod 1000 < $per_mille drop; }
}
NFT
    netns_impaired="nftables: ${loss} % loss each way; no delay (this kernel has no sch_netem)"
  else
    netns_impaired="nothing (neither sch_netem nor nftables here)"
    return 1
  fi
  echo "   $name's link: $netns_impaired"
}

netns_bytes() { ip netns exec "${NETNS_PREFIX}$1" cat "/sys/class/net/eth0/statistics/${2}_bytes"; }

netns_cleanup() {
  local name m
  for name in "${netns_hosts[@]}" sw; do
    ip netns pids "${NETNS_PREFIX}$name" 2> /dev/null | xargs -r kill -9 2> /dev/null
  done
  sleep 0.2
  for name in "${netns_hosts[@]}" sw; do ip netns delete "${NETNS_PREFIX}$name" 2> /dev/null; done
  for m in "${netns_mounts[@]}"; do umount -l "$m" 2> /dev/null; done
  netns_hosts=()
  netns_mounts=()
}
