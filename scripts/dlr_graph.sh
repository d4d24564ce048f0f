#!/usr/bin/env bash
# Start the DLR joint graph node by node, one process each, the way it is deployed
# without launch files; Ctrl-C (or --duration) stops every node cleanly (SIGTERM, which
# each node handles like Ctrl-C, then wait), so the recorder closes its MCAP file.
#
#   scripts/dlr_graph.sh [--mode lockstep|realtime] [--duration SECONDS] [--ros2-run]
#                        [--layout chain|distributed] [--output runs/NAME]
#                        [--config config/FILE.yaml] [--fifo PRIO]
#                        [--plant-loop timer|deadline] [--discovery localhost|subnet]
#                        [--robot-state on|off] [--print-env]
#
# --config picks the graph's parameters file (default config/dlr_joint.yaml; the
# tendon-sheath rig: config/tendon_rig.yaml; the identification's pull-up run:
# config/dlr_pull_up.yaml).
# --comedi [DEVICE] runs on a real COMEDI board (default /dev/comedi0): the bridge's
# backend becomes comedi, no plant node starts (the board is the plant), time is realtime.
#
# lockstep: the plant owns /clock and steps once per command (use_sim_time everywhere);
# --duration is simulated seconds (the plant ends there), however long they take.
# realtime: the plant steps on the wall clock (use_sim_time false).
# --layout: chain (the realtime default) runs the 1 ms chain -- plant, daq_bridge,
# joint_control -- as one loop in one process (`chain`, ubhand_bringup.chain), the 4 ms
# tasks -- trajectory, kinematics -- as one loop in another (`tasks`,
# ubhand_bringup.tasks), and the other nodes one process each; distributed (the lockstep
# default, the only lockstep layout) runs every node in its own process.
# --fifo PRIO runs the 1 kHz nodes (plant, daq_bridge, joint_control) under SCHED_FIFO at
# PRIO and the supervisor at PRIO + 10 (chrt; refused where the system does not permit
# it). The other nodes, the recorder among them, keep the normal scheduler.
# --plant-loop deadline steps the realtime plant on run_node's absolute-deadline loop
# instead of rclpy's 1 ms timer (the plant's parameter loop; distributed layout: the chain
# always runs on deadlines).
# --ros2-run starts each node with `ros2 run <pkg> <exe>` from a sourced colcon
# workspace instead of the executables in .venv/bin.
# Every process runs with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST (whatever the calling
# shell has set) and the shell's ROS_DOMAIN_ID, or a domain id of this run's own when the
# shell sets none (printed on stderr: a second terminal attaches with the same two).
# --discovery subnet is the explicit opt-in for a graph spread over several machines
# (DDS discovery on the local network); it is never taken from the environment.
# --robot-state on starts the robot_state node (robot_description and joint_states for
# rviz) where the config has its section: the default in lockstep; in realtime it is off
# unless asked, as one more reader of the 1 kHz stream costs the chain a third of its
# rate on a 2-core machine (docs/benchmarks.md).
# --print-env prints the ROS environment the nodes would get, and starts nothing.
set -euo pipefail
cd "$(dirname "$0")/.."

mode=lockstep
config=config/dlr_joint.yaml
plant_loop=timer
layout=""
duration=""
runner=venv
comedi_device=""
fifo=""
output="runs/dlr-$(date +%Y%m%d-%H%M%S)-multiprocess"
discovery=localhost
print_env=""
robot_state=""
while [ $# -gt 0 ]; do
  case "$1" in
    --mode) mode="$2"; shift 2 ;;
    --duration) duration="$2"; shift 2 ;;
    --ros2-run) runner=ros2; shift ;;
    --output) output="$2"; shift 2 ;;
    --config) config="$2"; shift 2 ;;
    --fifo) fifo="$2"; shift 2 ;;
    --plant-loop) plant_loop="$2"; shift 2 ;;
    --layout) layout="$2"; shift 2 ;;
    --comedi) if [ $# -gt 1 ] && [ "${2#--}" = "$2" ]; then comedi_device="$2"; shift 2;
              else comedi_device=/dev/comedi0; shift; fi; mode=realtime ;;
    --discovery) discovery="$2"; shift 2 ;;
    --robot-state) robot_state="$2"; shift 2 ;;
    --print-env) print_env=1; shift ;;
    -h|--help) sed -n '2,/^set -euo/p' "$0" | sed '$d'; exit 0 ;;
    *) echo "error: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
if [ -n "$fifo" ]; then
  case "$fifo" in ''|*[!0-9]*) echo "error: --fifo needs a priority 1-89, got '$fifo'" >&2; exit 2 ;; esac
  [ "$fifo" -ge 1 ] && [ "$fifo" -le 89 ] || { echo "error: --fifo needs a priority 1-89, got '$fifo'" >&2; exit 2; }
  chrt -f "$fifo" true 2>/dev/null || { echo "error: --fifo $fifo: SCHED_FIFO is not permitted here (chrt failed). Fix: run without --fifo, or grant CAP_SYS_NICE / an rtprio limit." >&2; exit 2; }
fi
case "$plant_loop" in
  timer|deadline) ;;
  *) echo "error: --plant-loop must be timer or deadline, got '$plant_loop'" >&2; exit 2 ;;
esac
case "$mode" in
  lockstep) sim_time=true; plant_mode=lockstep ;;
  realtime) sim_time=false; plant_mode=realtime ;;
  *) echo "error: --mode must be lockstep or realtime, got '$mode'" >&2; exit 2 ;;
esac
if [ -z "$layout" ]; then
  if [ "$mode" = realtime ]; then layout=chain; else layout=distributed; fi
fi
if [ -z "$robot_state" ]; then
  if [ "$mode" = realtime ]; then robot_state=off; else robot_state=on; fi
fi
case "$robot_state" in
  on|off) ;;
  *) echo "error: --robot-state must be on or off, got '$robot_state'" >&2; exit 2 ;;
esac
case "$layout" in
  chain) [ "$mode" = realtime ] || { echo "error: --layout chain is realtime only (in lockstep each node already runs when its input comes). Fix: --mode realtime, or --layout distributed." >&2; exit 2; } ;;
  distributed) ;;
  *) echo "error: --layout must be chain or distributed, got '$layout'" >&2; exit 2 ;;
esac

case "$discovery" in
  localhost) export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST ;;
  subnet) export ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET ;;
  *) echo "error: --discovery must be localhost or subnet, got '$discovery'" >&2; exit 2 ;;
esac
case "${ROS_DOMAIN_ID:-}" in
  ''|*[!0-9]*) export ROS_DOMAIN_ID=$(( 1 + $$ % 100 )) ;;
  *) export ROS_DOMAIN_ID ;;
esac
unset ROS_LOCALHOST_ONLY ROS_STATIC_PEERS
if [ -n "$print_env" ]; then
  echo "ROS_DOMAIN_ID=$ROS_DOMAIN_ID"
  echo "ROS_AUTOMATIC_DISCOVERY_RANGE=$ROS_AUTOMATIC_DISCOVERY_RANGE"
  exit 0
fi
echo "dlr_graph: ROS_DOMAIN_ID=$ROS_DOMAIN_ID, ROS_AUTOMATIC_DISCOVERY_RANGE=$ROS_AUTOMATIC_DISCOVERY_RANGE (attach a second shell with the same two)" >&2
if [ -e "$output" ]; then echo "error: --output $output exists; a recording never overwrites another. Fix: give a new name, or move it away." >&2; exit 2; fi
mkdir -p "$(dirname "$output")"

if [ "$runner" = venv ] && [ ! -x .venv/bin/plant ]; then
  echo "error: .venv is not set up; run 'make setup' first (or use --ros2-run)" >&2
  exit 2
fi

pids=()
names=()
start() {  # start <package> <executable> [param:=value ...]  (node-qualified: a -p for the
           # node's own section beats the file's, a bare -p would lose to it)
  local pkg="$1" exe="$2"; shift 2
  local cmd
  if [ "$runner" = ros2 ]; then cmd=(ros2 run "$pkg" "$exe"); else cmd=(".venv/bin/$exe"); fi
  local node="$exe" extra=() assignment prefix=()
  for assignment in "use_sim_time:=$sim_time" "$@"; do
    # The chain's and the tasks' nodes take node-qualified assignments as given
    # (node:param:=value).
    if [ "$exe" = chain ] || [ "$exe" = tasks ]; then extra+=(-p "$assignment"); else extra+=(-p "$node:$assignment"); fi
  done
  if [ -n "$fifo" ]; then
    case "$exe" in
      plant|daq_bridge|joint_control|chain) prefix=(chrt -f "$fifo") ;;
      supervisor) prefix=(chrt -f "$(( fifo + 10 ))") ;;
    esac
  fi
  "${prefix[@]}" "${cmd[@]}" --ros-args --params-file "$config" "${extra[@]}" &
  pids+=($!)
  names+=("$exe")
}
stop() {
  trap - INT TERM
  for pid in "${pids[@]}"; do kill -TERM "$pid" 2>/dev/null || true; done
  # Each node stops within a second; one that does not is killed after 20 s (and said,
  # with its Python stack: SIGUSR1 makes it print it).
  for _ in $(seq 200); do
    alive=0
    for pid in "${pids[@]}"; do kill -0 "$pid" 2>/dev/null && alive=1; done
    [ "$alive" = 0 ] && break
    sleep 0.1
  done
  for i in "${!pids[@]}"; do
    pid="${pids[$i]}"
    if kill -0 "$pid" 2>/dev/null; then
      echo "warning: process $pid (${names[$i]}) did not stop on SIGTERM; its stack:" >&2
      kill -USR1 "$pid" 2>/dev/null && sleep 0.5
      echo "warning: process $pid (${names[$i]}) killed" >&2
      kill -KILL "$pid" 2>/dev/null || true
    fi
    wait "$pid" 2>/dev/null || true
  done
  echo "graph stopped; recording (a rosbag2 bag folder): $output" >&2
}
trap 'stop; exit 130' INT TERM

[ -f "$config" ] || { echo "error: parameters file '$config' not found" >&2; exit 2; }
echo "graph of $config ($mode), ROS_DOMAIN_ID=$ROS_DOMAIN_ID, localhost only" >&2
start supervisor recorder "output:=$output"
start supervisor supervisor
if [ "$layout" = chain ]; then
  start ubhand_bringup tasks
else
  start ubhand_control trajectory
  start ubhand_control kinematics
fi
# robot_description and joint_states for rviz, for the devices that have a URDF (their
# parameters file has a robot_state section).
if [ "$robot_state" = on ] && grep -q '^robot_state:' "$config"; then
  start ubhand_control robot_state
fi
# The online identification of the element, where the config runs it
# (config/dlr_pull_up.yaml, the pull-up run of thesis 5.6).
if grep -q '^element_identification:' "$config"; then
  start ubhand_control element_identification
fi
if [ "$layout" = chain ]; then
  sleep 2 &        # let the other nodes discover each other before the chain starts;
  wait $!          # (waiting on a background sleep lets Ctrl-C run the trap at once)
  if [ -n "$comedi_device" ]; then
    start ubhand_bringup chain "daq_bridge:backend:=comedi" "daq_bridge:device:=$comedi_device"
  else
    start ubhand_bringup chain
  fi
else
  start ubhand_control joint_control
  if [ -n "$comedi_device" ]; then
    start daq_bridge daq_bridge "backend:=comedi" "device:=$comedi_device"
  else
    start daq_bridge daq_bridge
  fi
  sleep 2 &        # let every node discover the others before the plant starts time
  wait $!
fi
if [ "$layout" = distributed ] && [ -z "$comedi_device" ]; then
  if [ "$mode" = lockstep ] && [ -n "$duration" ]; then
    start tendon_sim plant "mode:=$plant_mode" "loop:=$plant_loop" "end_time:=$duration"
  else
    start tendon_sim plant "mode:=$plant_mode" "loop:=$plant_loop"
  fi
fi

if [ -n "$duration" ] && [ "$mode" = lockstep ] && [ -z "$comedi_device" ]; then
  # Lockstep: --duration is simulated time; the plant ends when it gets there, however
  # long that takes on this machine.
  wait "${pids[-1]}" || true
  stop
elif [ -n "$duration" ]; then
  sleep "$duration" &      # in the background, so Ctrl-C interrupts the wait at once
  wait $!
  stop
else
  wait
fi
