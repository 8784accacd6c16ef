"""deploy/run-hosts.sh's JSON work: the hosts file read and checked in one place (it prints shell assignments, every value quoted), and the fleet config's launch values."""
import ipaddress, json, re, shlex, sys


def plan(argv):
    """HOSTS.json HERE: the hosts file checked, as shell assignments (every value quoted)."""
    path, here = argv[1], argv[2]
    def fail(msg):
        print("run-hosts: %s: %s" % (path, msg), file=sys.stderr)
        sys.exit(2)
    # Every value is checked for its type and range here, and every value that reaches a shell (this
    # one's or a remote host's) is quoted there: a hosts file cannot run code.
    def integer(where, v, lo, hi):
        if not isinstance(v, int) or isinstance(v, bool) or not lo <= v <= hi:
            fail("%s must be an integer in [%d, %d], not %s" % (where, lo, hi, json.dumps(v)))
        return v
    def flag(where, v):
        if not isinstance(v, bool):
            fail("%s must be true or false, not %s" % (where, json.dumps(v)))
        return v
    def text(where, v):  # a path or a free value: any characters but NUL and line breaks (it is quoted)
        if not isinstance(v, str) or not v or re.search(r"[\x00\n\r]", v):
            fail("%s must be a non-empty string on one line, not %s" % (where, json.dumps(v)))
        return v
    def address(where, v):  # an IP address or a host name, nothing a shell or ssh could read as more
        if isinstance(v, str):
            try:
                return str(ipaddress.ip_address(v))
            except ValueError:
                if re.fullmatch(r"[A-Za-z0-9](?:[A-Za-z0-9.-]{0,252})", v):
                    return v
        fail("%s must be an IP address or a host name, not %s" % (where, json.dumps(v)))
    try:
        h = json.load(open(path))
    except OSError as e:
        fail("cannot read it (%s)" % e.strerror)
    except ValueError as e:
        fail("not JSON (%s)" % e)
    if not isinstance(h, dict):
        fail("must be a JSON object")
    top = {"config", "transport", "root", "build", "domain", "security", "discovery", "discovery_port", "netns_prefix", "env",
           "hosts"}
    host_keys = {"name", "address", "ssh", "learner", "discovery", "actors", "monitor", "prometheus_port", "http_port", "shm"}
    for k in h:
        if k not in top:
            fail("unknown key '%s' (allowed: %s)" % (k, ", ".join(sorted(top))))
    transport = h.get("transport", "ssh")
    if transport not in ("ssh", "netns"):
        fail("transport must be ssh or netns, not %r" % transport)
    if "config" not in h or not isinstance(h["config"], str):
        fail("'config' (the fleet config, a path relative to root) is required")
    hosts = h.get("hosts")
    if not isinstance(hosts, list) or not hosts:
        fail("'hosts' must be a non-empty list")
    names, learners, actors, servers, monitors = set(), [], 0, [], []
    out = []
    for i, e in enumerate(hosts):
        if not isinstance(e, dict):
            fail("hosts[%d] must be an object" % i)
        for k in e:
            if k not in host_keys:
                fail("hosts[%d]: unknown key '%s' (allowed: %s)" % (i, k, ", ".join(sorted(host_keys))))
        n = e.get("name")
        if not isinstance(n, str) or not n.replace("-", "").replace("_", "").isalnum() or n in names:
            fail("hosts[%d]: 'name' must be a unique word of letters, digits, - and _" % i)
        names.add(n)
        if "address" not in e:
            fail("host %s: 'address' (the IP the others reach it at) is required" % n)
        e["address"] = address("host %s: 'address'" % n, e["address"])
        a = integer("host %s: 'actors'" % n, e.get("actors", 0), 0, 256)
        for k in ("learner", "discovery", "monitor"):
            flag("host %s: '%s'" % (n, k), e.get(k, False))
        if "ssh" in e and (not isinstance(e["ssh"], str) or not re.fullmatch(r"[A-Za-z0-9_][A-Za-z0-9._-]*(@[A-Za-z0-9._-]+)?", e["ssh"])):
            fail("host %s: 'ssh' must be a host name or user@host (letters, digits, . _ -), not %s" % (n, json.dumps(e["ssh"])))
        integer("host %s: 'prometheus_port'" % n, e.get("prometheus_port", 9464), 1, 65535)
        if "http_port" in e:
            integer("host %s: 'http_port'" % n, e["http_port"], 1, 65535)
        if transport == "netns" and "shm" not in e:
            fail("host %s: transport netns needs 'shm' (the host's own /dev/shm folder)" % n)
        if "shm" in e:
            text("host %s: 'shm'" % n, e["shm"])
        if e.get("learner"):
            learners.append(n)
        if e.get("discovery"):
            servers.append(n)
        if e.get("monitor"):
            monitors.append(n)
        actors += a
        out.append("host_names+=(%s)" % shlex.quote(n))
        for k, v in (("addr", e["address"]), ("ssh", e.get("ssh", n)), ("actors", a), ("shm", e.get("shm", "")),
                     ("prom", e.get("prometheus_port", 9464)), ("http", e.get("http_port", ""))):
            out.append("host_%s[%s]=%s" % (k, shlex.quote(n), shlex.quote(str(v))))
    if len(learners) != 1:
        fail("exactly one host must have \"learner\": true (found %d)" % len(learners))
    if actors == 0:
        fail("no host runs actors")
    port = integer("'discovery_port'", h.get("discovery_port", 11811), 1, 65535)
    integer("'domain'", h.get("domain", 0), 0, 232)  # the DDS port mapping's last domain
    text("'config'", h["config"])
    for k in ("root", "build", "security"):
        if k in h and not (k == "security" and h[k] == ""):
            text("'%s'" % k, h[k])
    if "netns_prefix" in h and (not isinstance(h["netns_prefix"], str) or not re.fullmatch(r"[A-Za-z0-9_-]*", h["netns_prefix"])):
        fail("'netns_prefix' must be letters, digits, - and _, not %s" % json.dumps(h["netns_prefix"]))
    mode = h.get("discovery", "peers" if h.get("security") else "server")
    if mode not in ("server", "peers"):
        fail("discovery must be server or peers, not %r" % mode)
    if mode == "server" and h.get("security"):
        fail("a secured fleet cannot use the discovery server with Fast DDS 2.9 (secure discovery servers came in "
             "2.10): use \"discovery\": \"peers\" (unicast announcements to every host's address)")
    if mode == "server" and not servers:
        fail("discovery server: at least one host needs \"discovery\": true (the first is server 0, the next the backup)")
    if mode == "peers":
        servers = []
    env = h.get("env", {})
    if not isinstance(env, dict):
        fail("'env' must map variable names to values")
    for k, v in env.items():
        if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", k):
            fail("'env': %s is not a variable name (letters, digits and _)" % json.dumps(k))
        if isinstance(v, bool) or not isinstance(v, (str, int, float)) or re.search(r"[\x00\n\r]", str(v)):
            fail("'env': %s must be a string or a number on one line, not %s" % (k, json.dumps(v)))
    val = dict(TRANSPORT=transport, CONFIG=h["config"], ROOT=h.get("root", here), BUILD=h.get("build", "build"),
               DOMAIN=h.get("domain", 0), SECURITY=h.get("security", ""), NETNS_PREFIX=h.get("netns_prefix", ""),
               LEARNER_HOST=learners[0], DISCOVERY_PORT=port,
               ROS_DS=";".join("%s:%d" % (dict((x["name"], x["address"]) for x in hosts)[s], port) for s in servers),
               PEERS=",".join(x["address"] for x in hosts) if mode == "peers" else "")
    for k, v in val.items():
        out.append("%s=%s" % (k, shlex.quote(str(v))))
    out.append("server_hosts=(%s)" % " ".join(shlex.quote(s) for s in servers))
    out.append("monitor_hosts=(%s)" % " ".join(shlex.quote(s) for s in monitors))
    out.append("extra_env=(%s)" % " ".join(shlex.quote("%s=%s" % (k, v)) for k, v in env.items()))
    print("\n".join(out))


def launch(argv):
    """The launch plan's duration and run directory."""
    c = json.loads(argv[1])
    print(c["duration_s"], c["run_dir"])


COMMANDS = {"plan": plan, "launch": launch}

if __name__ == "__main__":
    if len(sys.argv) < 2 or sys.argv[1] not in COMMANDS:
        sys.exit("usage: hosts.py {plan|launch} ARGS..." )
    sys.exit(COMMANDS[sys.argv[1]]([sys.argv[0]] + sys.argv[2:]))
