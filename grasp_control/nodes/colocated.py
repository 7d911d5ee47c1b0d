"""sim_pd_fingers: the MuJoCo bridge and both PD finger levels in one process, one executor.

Three nodes in one process: the tightest loop of the Fig. 4.6 tree.

The nodes are the ordinary ``sim_bridge``, ``pd_left`` and ``pd_right`` (same classes, same
parameters, same /diagnostics, same /pd_<side>/state up and /pd_<side>/expected down the tree);
only the 1 kHz edge between the simulator and each PD level is a function call
(:class:`grasp_control.nodes.proxies.LocalLeaf`) instead of two DDS hops per step. Why it
matters here: an rclpy round trip between processes costs ~0.7 ms p50 on this machine (the
benchmark's floor), more than the 1 ms sim step it would have to fit in twice per step; the
feedforward (500 Hz) and computed-torque (100 Hz) levels stay separate processes.

Usage (what ``bringup`` runs for a ``"sim_pd_fingers:sim_bridge"`` entry)::

    sim_pd_fingers --ros-args [-r __node:=sim_bridge] --params-file PARAMS.yaml [-p NAME:=VALUE ...]

Each node reads its own section of PARAMS.yaml (``sim_bridge``, ``pd_left``, ``pd_right``: fixed
names). ``-p`` overrides go to every node that
declares the parameter (``mode`` to all three, ``duration`` etc. to the bridge only). A
``__node`` remap is ignored (it would give all three nodes one name). The finger joint states
are still published for observers at the bridge's ``contacts_rate``; hosted efforts are not
published.
"""
from __future__ import annotations

import sys

from grasp_control.nodes.common import ConfigError, run_node
from grasp_control.nodes.hand_nodes import FF_PARAMS, PD_PARAMS, FFFingers, PdFinger
from sim_bridge.node import PARAMS as BRIDGE_PARAMS, SimBridge

__all__ = ["main", "main_with_ff", "PD_NODES"]

PD_NODES = ("pd_left", "pd_right")
SUMMARY = __doc__.strip().splitlines()[0]


def _ros_args(argv: list[str]) -> tuple[list[str], list[tuple[str, str]]]:
    """(params files, [(name, value)] of -p overrides) from the --ros-args part of argv."""
    if "--ros-args" not in argv:
        return [], []
    a = argv[argv.index("--ros-args") + 1:]
    files, over, i = [], [], 0
    while i < len(a):
        tok = a[i]
        if tok == "--ros-args":
            i += 1
            continue
        if tok == "--":
            break
        if tok == "--params-file" and i + 1 < len(a):
            files.append(a[i + 1])
            i += 2
            continue
        if tok in ("-p", "--param") and i + 1 < len(a):
            k, sep, v = a[i + 1].partition(":=")
            if not sep:
                raise ConfigError(f"argument '-p {a[i + 1]}' must be NAME:=VALUE")
            over.append((k, v))
            i += 2
            continue
        if tok in ("-r", "--remap") and i + 1 < len(a):
            i += 2            # remaps are per node here (a __node remap would rename all three)
            continue
        i += 1
    return files, over


def _cli(files, over, declared) -> list[str]:
    args = ["--ros-args"]
    for f in files:
        args += ["--params-file", f]
    for k, v in over:
        if k in declared:
            args += ["-p", f"{k}:={v}"]
    return args


_COMMON = {"diagnostics_period", "use_sim_time"}


def build(nodes: list, argv: list[str], with_ff: bool = False) -> None:
    """sim_bridge + pd_left + pd_right (+ ff_fingers) in this process, appended to ``nodes``."""
    prog = "sim_fingers" if with_ff else "sim_pd_fingers"
    files, over = _ros_args(argv)
    bridge_keys = {p.name for p in BRIDGE_PARAMS} | _COMMON
    pd_keys = {p.name for p in PD_PARAMS} | _COMMON
    ff_keys = {p.name for p in FF_PARAMS} | _COMMON
    known = bridge_keys | pd_keys | (ff_keys if with_ff else set())
    for k, _ in over:
        if k not in known:
            raise ConfigError(f"parameter '{k}' (-p) is declared by none of the nodes of {prog}")
    bridge = SimBridge(cli_args=_cli(files, over, bridge_keys), use_global_arguments=False)
    nodes.append(bridge)
    if bridge.scenario != "hand":
        raise ConfigError(f"parameter 'scenario' = {bridge.scenario!r}: {prog} hosts the hand's fingers")
    pds = {}
    for name in PD_NODES:
        pds[name.split("_", 1)[1]] = pd = PdFinger(bridge=bridge, use_global_arguments=False,
                                                   cli_args=_cli(files, over, pd_keys) + ["-r", f"__node:={name}"])
        nodes.append(pd)
    if with_ff:
        nodes.append(FFFingers(local_pd=pds, use_global_arguments=False,
                               cli_args=_cli(files, over, ff_keys) + ["-r", "__node:=ff_fingers"]))


def _params(with_ff: bool):
    out, seen = [], set()
    for p in list(BRIDGE_PARAMS) + list(PD_PARAMS) + (list(FF_PARAMS) if with_ff else []):
        if p.name not in seen:
            seen.add(p.name)
            out.append(p)
    return out


def main(argv=None):
    argv = list(sys.argv if argv is None else argv)
    sys.exit(run_node(lambda nodes: build(nodes, argv), "sim_pd_fingers", SUMMARY, _params(False), argv,
                      several=True))


def main_with_ff(argv=None):
    """sim_fingers: sim_bridge, pd_left, pd_right and ff_fingers in one process, every edge below
    the hand level a function call; only ct_hand (100 Hz) is across DDS."""
    argv = list(sys.argv if argv is None else argv)
    sys.exit(run_node(lambda nodes: build(nodes, argv, with_ff=True), "sim_fingers",
                      "sim_fingers: sim_bridge, both PD levels and the feedforward level in one process, one executor",
                      _params(True), argv, several=True))


if __name__ == "__main__":
    main()
