#!/usr/bin/env bash
# A single-node Slurm cluster on this machine, for tests and for trying the job scripts:
#   scripts/slurm/local-cluster.sh start   # munged, slurmctld and slurmd on localhost (as root)
#   scripts/slurm/local-cluster.sh stop
# Needs Debian's slurm-wlm and munge (apt-get install slurm-wlm munge). It writes a minimal
# /etc/slurm/slurm.conf (SlurmUser=root, proctrack/linuxproc, task/none: no cgroups needed) with
# one node, `localhost`, that has all of this machine's CPUs, and waits until the node is idle.
set -euo pipefail

conf=/etc/slurm/slurm.conf

start() {
    mkdir -p /etc/slurm /etc/munge /var/spool/slurmctld /var/spool/slurmd /var/log/slurm \
        /run/munge /var/lib/munge /var/log/munge
    if [ ! -s /etc/munge/munge.key ]; then
        dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none
    fi
    chown -R munge:munge /etc/munge /run/munge /var/lib/munge /var/log/munge
    chmod 0700 /etc/munge
    chmod 0400 /etc/munge/munge.key
    if ! pgrep -x munged >/dev/null; then
        runuser -u munge -- /usr/sbin/munged
    fi
    cat >"$conf" <<CONF
ClusterName=snakegait-local
SlurmctldHost=localhost
SlurmUser=root
AuthType=auth/munge
CredType=cred/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
StateSaveLocation=/var/spool/slurmctld
SlurmdSpoolDir=/var/spool/slurmd
SlurmctldLogFile=/var/log/slurm/slurmctld.log
SlurmdLogFile=/var/log/slurm/slurmd.log
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
NodeName=localhost CPUs=$(nproc) State=UNKNOWN
PartitionName=local Nodes=localhost Default=YES MaxTime=INFINITE State=UP
CONF
    pgrep -x slurmctld >/dev/null || slurmctld
    pgrep -x slurmd >/dev/null || slurmd -N localhost
    for _ in $(seq 1 60); do
        if sinfo -h -o '%T' 2>/dev/null | grep -qx 'idle'; then
            echo "slurm: localhost idle with $(nproc) CPUs"
            return 0
        fi
        sleep 1
    done
    echo "slurm: the node did not come up; see /var/log/slurm/" >&2
    return 1
}

stop() {
    scancel --user=root 2>/dev/null || true
    pkill -x slurmd 2>/dev/null || true
    pkill -x slurmctld 2>/dev/null || true
    pkill -x munged 2>/dev/null || true
    echo "slurm: stopped"
}

case "${1:-}" in
start) start ;;
stop) stop ;;
*)
    echo "usage: $0 start|stop" >&2
    exit 2
    ;;
esac
