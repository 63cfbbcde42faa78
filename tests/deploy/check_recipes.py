#!/usr/bin/env python3
"""Checks deploy/'s recipes against the binaries, so they cannot drift from the code (issue 14).

Parses every Kubernetes manifest as YAML (python3-yaml), the systemd units' ExecStart lines and
the Slurm script's worker command line, and checks that:
  - every flag they pass to gonio-coordinator / gonio-worker appears in that binary's --help;
  - every GONIO_* environment variable they set is read by the binary (named in its --help) or
    expanded into its arguments ($(VAR) in Kubernetes, ${VAR} in systemd and bash);
  - every container port, Service targetPort and probe port is the port the coordinator is told
    to --listen on, and gRPC probe services are ones the coordinator reports through
    grpc.health.v1;
  - the images and commands are the shipped binaries;
  - no recipe passes --insecure (issue 27: secure by default), comments aside;
  - every metric a HorizontalPodAutoscaler asks for is, by its exact name, one the coordinator
    exports on /metrics (read from a coordinator started here on 127.0.0.1);
  - a coordinator with TLS has no gRPC probes (kubelet's cannot speak TLS).
Prints one line per check and exits 1 on the first list of problems.

Usage: check_recipes.py SOURCE_DIR BIN_DIR
"""
import glob
import os
import re
import shlex
import subprocess
import sys
import tempfile
import time
import urllib.request

import yaml

BINARIES = ("gonio-coordinator", "gonio-worker")
# The services the coordinator marks SERVING in grpc.health.v1 (server/coordinator.cpp), and ""
# for the server as a whole.
HEALTH_SERVICES = {"", "gonio.proto.JobService", "gonio.proto.WorkerService",
                   "gonio.proto.BrdfService"}

problems = []
checks = 0


def check(ok, what):
    global checks
    checks += 1
    if not ok:
        problems.append(what)


def help_text(bin_dir, binary):
    out = subprocess.run([os.path.join(bin_dir, binary), "--help"], capture_output=True,
                         text=True, timeout=30)
    if out.returncode != 0:
        sys.exit(f"{binary} --help exited {out.returncode}: {out.stderr}")
    return out.stdout


def flags_in(args):
    """The --flag names in a list of arguments (--a=b and --a b forms)."""
    return [a.split("=", 1)[0] for a in args if a.startswith("--")]


def flag_value(args, flag):
    for i, a in enumerate(args):
        if a == flag and i + 1 < len(args):
            return args[i + 1]
        if a.startswith(flag + "="):
            return a.split("=", 1)[1]
    return None


def check_command(where, binary, args, helps, env_names, expansion):
    """A command line of one of the binaries: its flags exist, its env vars are used."""
    check(binary in BINARIES, f"{where}: runs '{binary}', not one of {BINARIES}")
    if binary not in helps:
        return
    text = helps[binary]
    for f in flags_in(args):
        check(re.search(r"(^|\s)" + re.escape(f) + r"\b", text) is not None,
              f"{where}: {binary} has no flag {f} (not in its --help)")
    joined = " ".join(args)
    for name in env_names:
        if not name.startswith("GONIO_"):
            expanded = re.search(expansion(name), joined) is not None
            check(expanded, f"{where}: sets {name} but never uses it")
            continue
        expanded = re.search(expansion(name), joined) is not None
        read = ("$" + name) in text
        check(expanded or read,
              f"{where}: sets {name}, which {binary} does not read (not in its --help) "
              f"and the command line does not expand")


def kubernetes(source, helps, bin_dir):
    files = sorted(glob.glob(os.path.join(source, "deploy/kubernetes/*.yaml")))
    check(len(files) >= 3, "deploy/kubernetes: expected the kustomization and two manifests")
    docs = []
    for path in files:
        with open(path) as f:
            for doc in yaml.safe_load_all(f):
                if doc is not None:
                    docs.append((os.path.relpath(path, source), doc))
    kinds = {d["kind"] for _, d in docs}
    for kind in ("StatefulSet", "Deployment", "Service", "HorizontalPodAutoscaler",
                 "Kustomization"):
        check(kind in kinds, f"deploy/kubernetes: no {kind}")
    listen_ports = set()
    metrics_ports = set()
    hpa_metrics = []
    named_ports = {}
    service_ports = []
    services = {}
    worker_targets = []
    for where, d in docs:
        if d["kind"] == "Kustomization":
            for r in d.get("resources", []):
                check(os.path.exists(os.path.join(source, "deploy/kubernetes", r)),
                      f"{where}: resource {r} missing")
            continue
        if d["kind"] == "Service":
            services[d["metadata"]["name"]] = [p["port"] for p in d["spec"]["ports"]]
            for p in d["spec"]["ports"]:
                service_ports.append((where, p))
            continue
        if d["kind"] == "HorizontalPodAutoscaler":
            for m in d["spec"].get("metrics", []):
                kind = m.get("type", "")
                source_spec = m.get(kind[:1].lower() + kind[1:], {}) if kind else {}
                name = (source_spec.get("metric") or {}).get("name")
                if kind in ("External", "Pods", "Object"):
                    check(name is not None, f"{where}: {kind} metric without a name")
                    if name:
                        hpa_metrics.append((where, name))
            continue
        if d["kind"] not in ("StatefulSet", "Deployment"):
            continue
        spec = d["spec"]["template"]["spec"]
        for c in spec["containers"]:
            cw = f"{where}: {d['kind']} {d['metadata']['name']} container {c['name']}"
            check(c.get("image", "").split(":")[0] == "gonio", f"{cw}: image is not gonio")
            cmd = c.get("command", [])
            check(len(cmd) == 1, f"{cw}: command should be the binary alone")
            binary = cmd[0] if cmd else ""
            args = [str(a) for a in c.get("args", [])]
            env = [e["name"] for e in c.get("env", [])]
            check_command(cw, binary, args, helps, env,
                          lambda n: r"\$\(" + re.escape(n) + r"\)")
            listen = flag_value(args, "--listen")
            ports = c.get("ports", [])
            if binary == "gonio-coordinator":
                check(listen is not None, f"{cw}: no --listen")
                check(flag_value(args, "--data-dir") is not None, f"{cw}: no --data-dir")
                if listen:
                    listen_ports.add(int(listen.rsplit(":", 1)[1]))
                metrics = flag_value(args, "--metrics-listen")
                if metrics:
                    listen_ports.add(int(metrics.rsplit(":", 1)[1]))
                    metrics_ports.add(int(metrics.rsplit(":", 1)[1]))
                tls = flag_value(args, "--tls-cert") is not None
                mounts = {m["mountPath"] for m in c.get("volumeMounts", [])}
                check(flag_value(args, "--data-dir") in mounts,
                      f"{cw}: --data-dir is not on a mounted volume")
                check(d["kind"] == "StatefulSet" and d["spec"].get("replicas") == 1,
                      f"{cw}: the coordinator must be a StatefulSet of one replica")
                check(bool(d["spec"].get("volumeClaimTemplates")),
                      f"{cw}: no persistent volume for the store")
            for p in ports:
                check(p["containerPort"] in listen_ports,
                      f"{cw}: containerPort {p['containerPort']} is not the --listen or "
                      f"--metrics-listen port")
                if "name" in p:
                    named_ports[p["name"]] = p["containerPort"]
            for probe_name in ("readinessProbe", "livenessProbe"):
                probe = c.get(probe_name)
                if binary == "gonio-coordinator" and tls:
                    # kubelet's gRPC probes speak plaintext only: the metrics page instead.
                    http = (probe or {}).get("httpGet")
                    check(http is not None, f"{cw}: {probe_name} should be an httpGet of /metrics "
                          f"(kubelet's gRPC probes cannot speak TLS)")
                    if http:
                        port = named_ports.get(http["port"], http["port"])
                        check(port in metrics_ports and http.get("path") == "/metrics",
                              f"{cw}: {probe_name} is not /metrics on the --metrics-listen port")
                elif binary == "gonio-coordinator":
                    check(probe is not None and "grpc" in probe,
                          f"{cw}: {probe_name} should use grpc.health.v1")
                if probe and "grpc" in probe:
                    check(probe["grpc"]["port"] in listen_ports,
                          f"{cw}: {probe_name} port {probe['grpc']['port']} is not --listen's")
                    check(probe["grpc"].get("service", "") in HEALTH_SERVICES,
                          f"{cw}: {probe_name} asks about unknown service "
                          f"'{probe['grpc'].get('service')}'")
            if binary == "gonio-worker":
                names = set(env)
                check("GONIO_COORDINATOR" in names, f"{cw}: no GONIO_COORDINATOR")
                for e in c.get("env", []):
                    if e["name"] == "GONIO_COORDINATOR":
                        host, port = e["value"].rsplit(":", 1)
                        worker_targets.append((cw, host, int(port)))
    for where, p in service_ports:
        target = p.get("targetPort", p["port"])
        resolved = named_ports.get(target, target)
        check(resolved in listen_ports,
              f"{where}: Service targetPort {target} is not a coordinator port")
    for cw, host, port in worker_targets:
        check(host in services and port in services[host],
              f"{cw}: GONIO_COORDINATOR {host}:{port} is not a Service and port")
    exported = exported_metrics(bin_dir)
    for where, name in hpa_metrics:
        check(name in exported, f"{where}: the HPA asks for metric {name}, which the "
              f"coordinator's /metrics does not export (it has: "
              f"{', '.join(sorted(n for n in exported if n.startswith('gonio_')))})")
    print(f"kubernetes: {len(docs)} documents in {len(files)} files; HPA metrics "
          f"{[n for _, n in hpa_metrics]} against {len(exported)} exported names")


def exported_metrics(bin_dir):
    """Every metric name on a fresh coordinator's /metrics: # TYPE names and sample names."""
    with tempfile.TemporaryDirectory(prefix="gonio-check-recipes-") as d:
        proc = subprocess.Popen(
            [os.path.join(bin_dir, "gonio-coordinator"), "--listen", "127.0.0.1:0", "--data-dir",
             os.path.join(d, "data"), "--metrics-listen", "127.0.0.1:0"],
            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
        try:
            address = None
            deadline = time.time() + 60
            while address is None and time.time() < deadline:
                line = proc.stdout.readline()
                if not line:
                    break
                if line.startswith("metrics on "):
                    address = line[len("metrics on "):].strip()
            if address is None:
                sys.exit("gonio-coordinator did not report its metrics address")
            if not address.startswith("http"):
                address = "http://" + address
            if not address.endswith("/metrics"):
                address = address.rstrip("/") + "/metrics"
            text = urllib.request.urlopen(address, timeout=30).read().decode()
        finally:
            proc.terminate()
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
    names = set()
    for line in text.splitlines():
        if line.startswith("# TYPE "):
            names.add(line.split()[2])
        elif line and not line.startswith("#"):
            names.add(re.split(r"[{\s]", line, 1)[0])
    return names


def no_insecure(source):
    """No recipe passes --insecure (comments may explain why not)."""
    paths = (glob.glob(os.path.join(source, "deploy/kubernetes/*")) +
             glob.glob(os.path.join(source, "deploy/systemd/*")) +
             glob.glob(os.path.join(source, "deploy/slurm/*")) +
             [os.path.join(source, "deploy/Dockerfile")])
    for path in sorted(paths):
        where = os.path.relpath(path, source)
        for n, line in enumerate(open(path), 1):
            code = line.split("#", 1)[0] if not line.lstrip().startswith("#!") else ""
            check("--insecure" not in code, f"{where}:{n}: passes --insecure")
    print(f"insecure: {len(paths)} recipe files")


def systemd(source, helps):
    units = sorted(glob.glob(os.path.join(source, "deploy/systemd/*.service")))
    check(len(units) == 2, "deploy/systemd: expected two units")
    for path in units:
        where = os.path.relpath(path, source)
        text = open(path).read().replace("\\\n", " ")
        env = re.findall(r"^Environment=(\w+)=", text, re.M)
        env_file = re.search(r"^EnvironmentFile=-?(\S+)", text, re.M)
        check(env_file is not None, f"{where}: no EnvironmentFile")
        m = re.search(r"^ExecStart=(.*)$", text, re.M)
        check(m is not None, f"{where}: no ExecStart")
        if not m:
            continue
        argv = shlex.split(m.group(1))
        binary = os.path.basename(argv[0])
        check_command(where, binary, argv[1:], helps, env,
                      lambda n: r"\$\{" + re.escape(n) + r"\}")
        sample = os.path.join(source, "deploy/systemd",
                              "coordinator.env" if "coordinator" in binary else "worker.env")
        for line in open(sample):
            line = line.strip()
            if line and not line.startswith("#"):
                name = line.split("=", 1)[0]
                check(name in env, f"{sample}: {name} is not a variable {where} knows")
        if binary == "gonio-coordinator":
            check("--data-dir /var/lib/gonio" in m.group(1), f"{where}: data not in /var/lib/gonio")
    print(f"systemd: {len(units)} units")


def slurm(source, helps):
    path = os.path.join(source, "deploy/slurm/gonio-workers.sbatch")
    where = os.path.relpath(path, source)
    text = open(path).read().replace("\\\n", " ")
    syntax = subprocess.run(["bash", "-n", path], capture_output=True, text=True)
    check(syntax.returncode == 0, f"{where}: bash -n: {syntax.stderr.strip()}")
    m = re.search(r'^exec "\$worker" (.*)$', text, re.M)
    check(m is not None, f"{where}: no exec of the worker")
    if m:
        args = shlex.split(m.group(1))
        check_command(where, "gonio-worker", args, helps, [], lambda n: n)
        check("SLURM_CPUS_PER_TASK" in text, f"{where}: threads not from SLURM_CPUS_PER_TASK")
        # Issue 27: workers give their nodes back when the queue drains, and a lost node's
        # array task goes back to Slurm's queue.
        check("--exit-when-idle" in args, f"{where}: the worker is not run with --exit-when-idle")
    check(re.search(r"^#SBATCH --requeue\b", text, re.M) is not None, f"{where}: no --requeue")
    check(re.search(r"^#SBATCH --time=", text, re.M) is not None, f"{where}: no --time")
    print("slurm: 1 script")


def main():
    source, bin_dir = sys.argv[1], sys.argv[2]
    helps = {b: help_text(bin_dir, b) for b in BINARIES}
    kubernetes(source, helps, bin_dir)
    no_insecure(source)
    systemd(source, helps)
    slurm(source, helps)
    for p in problems:
        print("PROBLEM:", p)
    print(f"{checks} checks, {len(problems)} problems")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
