# A one-node Slurm cluster on this machine, for the batch tests: sourced, it
# gives slurm_start DIR and slurm_stop. munged, slurmctld and slurmd run in
# the foreground of background jobs, with their own key, sockets, ports,
# state and logs under DIR, so nothing of the machine's own Slurm or munge
# (if any) is touched. They are stopped by the PIDs started here, never by
# name. Needs root (slurmd runs the jobs as their user) and Debian's
# slurm-wlm and munge.
#
# After slurm_start: SLURM_CONF is exported, so sbatch, squeue, scancel and
# sinfo talk to this cluster; SLURM_NODE is the node's name.

SLURM_PIDS=()

slurm_have() {
  for p in munged mungekey slurmctld slurmd sbatch squeue scancel sinfo; do
    command -v "$p" >/dev/null 2>&1 || PATH="$PATH:/usr/sbin" command -v "$p" >/dev/null 2>&1 || { echo "$p"; return 1; }
  done
}

# A free TCP port on localhost (bash's /dev/tcp: a refused connection means free).
slurm_free_port() {
  local p
  for _ in $(seq 1 200); do
    p=$(( 20000 + RANDOM % 20000 ))
    if ! (exec 3<>"/dev/tcp/127.0.0.1/$p") 2>/dev/null; then echo "$p"; return 0; fi
  done
  return 1
}

slurm_start() {
  local dir=$1
  export PATH="$PATH:/usr/sbin"
  mkdir -p "$dir"/{munge,state,spool,log}
  chmod 700 "$dir/munge"
  mungekey --create --keyfile="$dir/munge/munge.key" --force >/dev/null 2>&1 ||
    dd if=/dev/urandom of="$dir/munge/munge.key" bs=1024 count=1 2>/dev/null
  chmod 600 "$dir/munge/munge.key"
  munged --foreground --force --socket="$dir/munge/munge.socket" --key-file="$dir/munge/munge.key" \
    --pid-file="$dir/munge/munged.pid" --log-file="$dir/log/munged.log" --seed-file="$dir/munge/seed" \
    >"$dir/log/munged.out" 2>&1 &
  SLURM_PIDS+=($!)
  for _ in $(seq 1 100); do [ -S "$dir/munge/munge.socket" ] && break; sleep 0.1; done
  [ -S "$dir/munge/munge.socket" ] || { echo "munged did not start:"; cat "$dir/log/munged.out" "$dir/log/munged.log" 2>/dev/null; return 1; }

  SLURM_NODE=speechface-node
  local cport dport cpus mem
  cport=$(slurm_free_port) && dport=$(slurm_free_port) || { echo "no free port"; return 1; }
  cpus=$(nproc)
  mem=$(( $(awk '/MemTotal/ {print $2}' /proc/meminfo) / 1024 / 2 ))
  export SLURM_CONF="$dir/slurm.conf"
  cat >"$SLURM_CONF" <<EOF
ClusterName=speechface-test
SlurmctldHost=localhost(127.0.0.1)
SlurmctldPort=$cport
SlurmdPort=$dport
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$dir/munge/munge.socket
CredType=cred/munge
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
SlurmdParameters=config_overrides
KillWait=5
MinJobAge=300
InactiveLimit=0
SlurmctldTimeout=30
SlurmdTimeout=30
NodeName=$SLURM_NODE NodeAddr=127.0.0.1 NodeHostname=localhost CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=test Nodes=$SLURM_NODE Default=YES MaxTime=INFINITE State=UP OverSubscribe=NO
EOF
  slurmctld -D -i -f "$SLURM_CONF" >"$dir/log/slurmctld.out" 2>&1 &
  SLURM_PIDS+=($!)
  slurmd -D -N "$SLURM_NODE" -f "$SLURM_CONF" >"$dir/log/slurmd.out" 2>&1 &
  SLURM_PIDS+=($!)
  local state=""
  for _ in $(seq 1 300); do
    state=$(sinfo -h -N -n "$SLURM_NODE" -o '%t' 2>/dev/null | head -1)
    case "$state" in idle|mix|alloc) return 0 ;; esac
    sleep 0.2
  done
  echo "the Slurm node did not come up (state '$state'):"
  tail -n 20 "$dir"/log/*.out "$dir"/log/slurmctld.log "$dir"/log/slurmd.log 2>/dev/null
  return 1
}

slurm_stop() {
  local p
  for p in "${SLURM_PIDS[@]}"; do kill -TERM "$p" 2>/dev/null; done
  for p in "${SLURM_PIDS[@]}"; do
    for _ in $(seq 1 100); do kill -0 "$p" 2>/dev/null || break; sleep 0.1; done
    kill -KILL "$p" 2>/dev/null
    wait "$p" 2>/dev/null
  done
  SLURM_PIDS=()
}
