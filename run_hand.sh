#!/usr/bin/env bash
# The main job of the README: the simulated hand hierarchy (Fig. 4.6 by default) as separate
# ROS 2 node processes, lift-and-rotate, 10 s of sim time in lockstep, then a summary.
# Sets the project up first if needed (./setup.sh).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
usage() {
  cat <<USAGE
usage: ./run_hand.sh [--hierarchy fig4.6|ct_top|pd_only] [--duration SIM_SECONDS] [--mode lockstep|realtime]
                     [--colocated | --colocated-ff | --one-process | --realtime] [--record BAG_DIR] [--json PATH]

Runs the planar two-fingered hand (Murray 1990, Fig. 4.5) in MuJoCo under the chosen control
hierarchy, one ROS 2 node per primitive level, and prints the box tracking error against ground
truth, the smallest friction-cone margin and the achieved rate of every level.
  --hierarchy  fig4.6 (PD 1 kHz / feedforward 500 Hz / computed torque 100 Hz; default),
               ct_top (centralized computed torque), pd_only (PD plus gravity at the joints)
  --duration   sim seconds (default 10)
  --mode       lockstep (deterministic; default) or realtime (wall-clock paced)
  --colocated  fig4.6 only: sim_bridge and both PD levels as three nodes in one process
               (params/hand_fig4_6_colocated.yaml; ~2x faster lockstep, same results bit for bit)
  --colocated-ff  fig4.6 only: ff_fingers in that process too, only ct_hand separate
               (params/hand_fig4_6_one_process_fingers.yaml; same results bit for bit)
  --one-process  fig4.6 only: every level in one process, every edge a function call
               (params/hand_fig4_6_one_process.yaml, sim_hand; the fastest lockstep, same results)
  --realtime   fig4.6 only: the tree tuned for real-time mode (params/hand_fig4_6_realtime.yaml:
               sim_bridge + PD levels in one process, the stepping thread under SCHED_FIFO —
               needs root or CAP_SYS_NICE —, feedforward at 200 Hz); implies --mode realtime
  --record     also record every topic into a rosbag2 MCAP bag
  --json       write the summary as JSON
USAGE
}
H=fig4.6; D=10; M=lockstep; C=0; EXTRA=()
while [[ $# -gt 0 ]]; do
  case "$1" in
    -h|--help) usage; exit 0;;
    --hierarchy) H="$2"; shift 2;;
    --duration) D="$2"; shift 2;;
    --mode) M="$2"; shift 2;;
    --colocated) C=1; shift;;
    --colocated-ff) C=2; shift;;
    --one-process) C=4; shift;;
    --realtime) C=3; M=realtime; shift;;
    --record|--json) EXTRA+=("$1" "$2"); shift 2;;
    *) echo "run_hand.sh: unknown option $1" >&2; usage >&2; exit 2;;
  esac
done
case "$H" in fig4.6) P=hand_fig4_6;; ct_top) P=hand_ct_top;; pd_only) P=hand_pd_only;;
  *) echo "run_hand.sh: unknown hierarchy '$H' (fig4.6, ct_top, pd_only)" >&2; exit 2;; esac
if [[ $C -ne 0 ]]; then
  [[ "$H" == fig4.6 ]] || { echo "run_hand.sh: --colocated/--colocated-ff/--one-process/--realtime exist for --hierarchy fig4.6 only" >&2; exit 2; }
  case $C in 1) P=hand_fig4_6_colocated;; 2) P=hand_fig4_6_one_process_fingers;; 3) P=hand_fig4_6_realtime;;
    4) P=hand_fig4_6_one_process;; esac
  if [[ $C -eq 3 && "$M" != realtime ]]; then echo "run_hand.sh: --realtime runs in realtime mode (drop --mode $M)" >&2; exit 2; fi
fi
"$ROOT/setup.sh"
# shellcheck disable=SC1091
. "$ROOT/env.sh"
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
exec bringup "$ROOT/params/$P.yaml" --duration "$D" --mode "$M" "${EXTRA[@]}"
