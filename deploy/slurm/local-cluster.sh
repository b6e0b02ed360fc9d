#!/bin/sh
# A one-node Slurm cluster on this machine, without systemd: munged, slurmctld and slurmd started directly,
# their configuration, state and logs under DIR. For trying a sweep's job array locally and for CI
# (docs/scale-out.md). Needs root and Debian's slurm-wlm and munge packages.
#
#   deploy/slurm/local-cluster.sh DIR        start; then `export SLURM_CONF=DIR/slurm.conf`
#   deploy/slurm/local-cluster.sh DIR stop   stop slurmd and slurmctld (munged is left running)
set -eu
root=${1:?usage: local-cluster.sh DIR [stop]}
root=$(cd "$(dirname "$root")" && pwd)/$(basename "$root")
if [ "${2:-}" = stop ]; then
  for d in slurmd slurmctld; do
    [ -f "$root/$d.pid" ] && kill "$(cat "$root/$d.pid")" 2>/dev/null || true
  done
  exit 0
fi
mkdir -p "$root/state" "$root/spool" "$root/log" "$root/munge"
host=$(hostname -s)
cpus=$(nproc)
cat > "$root/slurm.conf" <<CONF
ClusterName=vamflex-ci
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
StateSaveLocation=$root/state
SlurmdSpoolDir=$root/spool
SlurmctldPidFile=$root/slurmctld.pid
SlurmdPidFile=$root/slurmd.pid
SlurmctldLogFile=$root/log/slurmctld.log
SlurmdLogFile=$root/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SchedulerType=sched/backfill
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF="$root/slurm.conf"
mkdir -p /run/munge
chown munge:munge /run/munge 2>/dev/null || true
[ -f /etc/munge/munge.key ] || { dd if=/dev/urandom bs=1 count=1024 of=/etc/munge/munge.key 2>/dev/null; chown munge:munge /etc/munge/munge.key; chmod 400 /etc/munge/munge.key; }
pgrep -x munged >/dev/null || su -s /bin/sh munge -c /usr/sbin/munged || /usr/sbin/munged --force
slurmctld -f "$SLURM_CONF"
slurmd -f "$SLURM_CONF"
i=0
until sinfo -h -o %T 2>/dev/null | grep -qE '^(idle|mixed|allocated)'; do
  i=$((i+1)); [ $i -gt 30 ] && { echo "slurm did not come up"; sinfo; tail -20 "$root/log/"*.log; exit 1; }
  scontrol update nodename="$host" state=resume >/dev/null 2>&1 || true
  sleep 1
done
sinfo
echo "export SLURM_CONF=$SLURM_CONF"
