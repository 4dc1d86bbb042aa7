#!/usr/bin/env bash
# A single-node SLURM cluster on this machine, to try `snakemake --profile profiles/slurm`
# without a cluster (and for CI). Debian (12: slurm-wlm 22.05, munge), as root.
#
#   sudo tools/slurm_local.sh start    # install if needed, configure, start munged, slurmctld, slurmd
#   sudo tools/slurm_local.sh status   # daemons, node and queue; exit 0 when the cluster answers
#   sudo tools/slurm_local.sh stop     # cancel the jobs, stop the daemons this script started
#
# Idempotent: `start` on a running cluster checks it and returns; `stop` on a stopped one does
# nothing. The cluster: one node (this host, all its CPUs, SLURM_LOCAL_MEM_MB of memory, by default
# 20000 MB or the machine's memory less 2 GB if that is smaller) in one partition
# (SLURM_LOCAL_PARTITION, default "batch", the one profiles/slurm asks for). No accounting
# (no slurmdbd): the profile's status command is squeue for that reason. Everything talks over
# the loopback address. It writes /etc/slurm/slurm.conf (start) and removes it (stop), and refuses
# to touch one it did not write.
set -euo pipefail

PARTITION=${SLURM_LOCAL_PARTITION:-batch}
STATE=/run/slurm_local # pid files of the daemons this script started
CONF=/etc/slurm/slurm.conf
MARK="# written by lgswfs tools/slurm_local.sh"
PACKAGES=(munge slurmctld slurmd slurm-client)

say() { echo "slurm_local: $*"; }
die() {
    echo "slurm_local: error: $*" >&2
    exit 1
}

alive() { # alive PIDFILE: the process it names runs
    [[ -s $1 ]] && kill -0 "$(cat "$1")" 2>/dev/null
}

wait_for() { # wait_for SECONDS COMMAND...: poll once a second until COMMAND succeeds
    local n=$1
    shift
    for ((i = 0; i < n; i++)); do
        "$@" >/dev/null 2>&1 && return 0
        sleep 1
    done
    return 1
}

install_packages() {
    local missing=()
    for p in "${PACKAGES[@]}"; do
        dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
    done
    [[ ${#missing[@]} -eq 0 ]] && return 0
    command -v apt-get >/dev/null || die "not Debian (no apt-get): install ${missing[*]} yourself"
    say "installing ${missing[*]}"
    # The packages' scripts must not start the daemons with their default configuration: a
    # policy-rc.d that says no, unless the machine has one already (containers often do).
    local policy=/usr/sbin/policy-rc.d ours=0
    if [[ ! -e $policy ]]; then
        printf '#!/bin/sh\nexit 101\n' >"$policy"
        chmod 755 "$policy"
        ours=1
    fi
    local rc=0
    {
        apt-get update -q &&
            DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends "${missing[@]}"
    } >/tmp/slurm_local_apt.log 2>&1 || rc=$?
    [[ $ours -eq 1 ]] && rm -f "$policy"
    [[ $rc -eq 0 ]] || {
        tail -n 20 /tmp/slurm_local_apt.log >&2
        die "apt-get failed (log: /tmp/slurm_local_apt.log)"
    }
}

node_memory_mb() {
    local hw
    hw=$(slurmd -C | sed -n 's/.*RealMemory=\([0-9]*\).*/\1/p' | head -n 1)
    local mem=${SLURM_LOCAL_MEM_MB:-20000}
    if ((mem > hw - 2000)); then
        mem=$((hw - 2000))
    fi
    ((mem >= 1000)) || die "this machine has too little memory ($hw MB)"
    echo "$mem"
}

write_config() { # the slurm.conf of this cluster, on stdout
    local host=$1 mem=$2 topology
    # CPUs, sockets, cores and threads as slurmd sees them; the memory is ours (below the machine's)
    topology=$(slurmd -C | head -n 1 | grep -o 'CPUs=[0-9]* Boards=[0-9]* SocketsPerBoard=[0-9]* CoresPerSocket=[0-9]* ThreadsPerCore=[0-9]*')
    cat <<EOF
$MARK (stop removes it).
ClusterName=lgswfs-local
SlurmctldHost=$host(127.0.0.1)
SlurmUser=slurm
AuthType=auth/munge
StateSaveLocation=/var/lib/slurm/slurmctld
SlurmdSpoolDir=/var/lib/slurm/slurmd
SlurmctldPidFile=$STATE/slurmctld.pid
SlurmdPidFile=$STATE/slurmd.pid
SlurmctldLogFile=/var/log/slurm/slurmctld.log
SlurmdLogFile=/var/log/slurm/slurmd.log
# no cgroups (containers): processes tracked through /proc, no task binding
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
MpiDefault=none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
DefMemPerCPU=1000
# no accounting (no slurmdbd), as on most small test clusters: sacct cannot see the jobs
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/none
# squeue keeps a finished job for MinJobAge seconds; the executor plugin's squeue status needs
# at least 3 status intervals (it falls back to sacct below that)
MinJobAge=300
# a job that asks for more than a node or the partition has is refused at submission
EnforcePartLimits=ALL
KillWait=5
ReturnToService=2
SlurmdTimeout=300
InactiveLimit=0
NodeName=$host NodeAddr=127.0.0.1 $topology RealMemory=$mem State=UNKNOWN
PartitionName=$PARTITION Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
}

start_munge() {
    install -d -o munge -g munge -m 0700 /etc/munge /var/log/munge
    install -d -o munge -g munge -m 0711 /var/lib/munge
    install -d -o munge -g munge -m 0755 /run/munge
    if [[ ! -s /etc/munge/munge.key ]]; then
        say "creating the munge key"
        mungekey --create --keyfile=/etc/munge/munge.key
    fi
    chown munge:munge /etc/munge/munge.key
    chmod 0400 /etc/munge/munge.key
    if munge -n 2>/dev/null | unmunge >/dev/null 2>&1; then
        say "munged runs"
        return 0
    fi
    say "starting munged"
    runuser -u munge -- /usr/sbin/munged
    wait_for 10 bash -c 'munge -n | unmunge' || die "munged does not answer (see /var/log/munge/munged.log)"
    cp /run/munge/munged.pid "$STATE/munged.pid"
}

node_ready() { # the node takes jobs
    sinfo -h -N -n "$1" -o %t | grep -Eq '^(idle|mix|alloc)'
}

cmd_start() {
    [[ $(id -u) -eq 0 ]] || die "run as root"
    install_packages
    install -d -m 0755 "$STATE"
    local host mem
    host=$(hostname -s)
    mem=$(node_memory_mb)

    local new
    new=$(mktemp)
    write_config "$host" "$mem" >"$new"
    local restart=0
    if [[ -e $CONF ]] && ! grep -qF "$MARK" "$CONF"; then
        rm -f "$new"
        die "$CONF exists and was not written by this script: leaving it alone"
    fi
    if ! cmp -s "$new" "$CONF" 2>/dev/null; then
        say "writing $CONF (node $host, CPUs from slurmd -C, RealMemory=$mem MB, partition $PARTITION)"
        install -m 0644 "$new" "$CONF"
        restart=1
    fi
    rm -f "$new"
    install -d -o slurm -g slurm -m 0755 /var/lib/slurm/slurmctld /var/log/slurm
    install -d -m 0755 /var/lib/slurm/slurmd

    start_munge

    if [[ $restart -eq 1 ]] && { alive "$STATE/slurmctld.pid" || alive "$STATE/slurmd.pid"; }; then
        say "configuration changed: restarting the SLURM daemons"
        stop_slurm
    fi
    if alive "$STATE/slurmctld.pid"; then
        say "slurmctld runs"
    else
        say "starting slurmctld"
        slurmctld
    fi
    wait_for 30 scontrol ping || die "slurmctld does not answer (see /var/log/slurm/slurmctld.log)"
    if alive "$STATE/slurmd.pid"; then
        say "slurmd runs"
    else
        say "starting slurmd"
        slurmd
    fi
    if ! wait_for 30 node_ready "$host"; then
        # a node that was down when the controller last saw it comes back on request
        scontrol update nodename="$host" state=resume 2>/dev/null || true
        wait_for 30 node_ready "$host" || {
            sinfo -N -l >&2 || true
            tail -n 20 /var/log/slurm/slurmd.log >&2 || true
            die "node $host is not ready"
        }
    fi
    sinfo -N -o "%N %P %t %c %m"
}

stop_pidfile() { # stop_pidfile FILE: TERM the process it names, KILL after 20 s
    local f=$1
    alive "$f" || {
        rm -f "$f"
        return 0
    }
    local pid
    pid=$(cat "$f")
    kill -TERM "$pid" 2>/dev/null || true
    for ((i = 0; i < 20; i++)); do
        kill -0 "$pid" 2>/dev/null || break
        sleep 1
    done
    if kill -0 "$pid" 2>/dev/null; then
        kill -KILL "$pid" 2>/dev/null || true
    fi
    rm -f "$f"
}

stop_slurm() {
    if alive "$STATE/slurmctld.pid"; then
        local jobs
        jobs=$(squeue -h -o %A 2>/dev/null || true)
        if [[ -n $jobs ]]; then
            say "cancelling jobs: $(echo "$jobs" | tr '\n' ' ')"
            # shellcheck disable=SC2086
            scancel $jobs 2>/dev/null || true
            # shellcheck disable=SC2016 # expanded by that bash
            wait_for 30 bash -c '[[ -z $(squeue -h -t R,CG,PD -o %A) ]]' || say "jobs still running"
        fi
        scontrol shutdown >/dev/null 2>&1 || true
    fi
    stop_pidfile "$STATE/slurmd.pid"
    stop_pidfile "$STATE/slurmctld.pid"
}

remove_config() {
    # Without a controller, a slurm.conf makes every `scontrol` wait ~10 s for it, and the
    # executor plugin runs `scontrol show config` whenever Snakemake starts (any run, local too):
    # the configuration goes with the cluster (start writes it again).
    if [[ -e $CONF ]] && grep -qF "$MARK" "$CONF"; then
        rm -f "$CONF"
    fi
}

cmd_stop() {
    [[ $(id -u) -eq 0 ]] || die "run as root"
    if [[ ! -d $STATE ]]; then
        remove_config
        say "not running"
        return 0
    fi
    say "stopping"
    stop_slurm
    # munged only if this script started it
    stop_pidfile "$STATE/munged.pid"
    rmdir "$STATE" 2>/dev/null || true
    remove_config
    say "stopped"
}

cmd_status() {
    local rc=0
    for d in munged slurmctld slurmd; do
        if alive "$STATE/$d.pid"; then
            echo "$d: running (pid $(cat "$STATE/$d.pid"))"
        else
            echo "$d: not started by this script"
        fi
    done
    if command -v scontrol >/dev/null && scontrol ping >/dev/null 2>&1; then
        sinfo -N -o "%N %P %t %c %m"
        squeue
    else
        echo "no SLURM controller answers"
        rc=1
    fi
    return $rc
}

case ${1:-} in
start) cmd_start ;;
stop) cmd_stop ;;
status) cmd_status ;;
*)
    echo "usage: $0 start|stop|status" >&2
    exit 2
    ;;
esac
