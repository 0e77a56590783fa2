#!/usr/bin/env bash
# A real single-node SLURM on this machine, from Debian's packages, to run the pipeline through
# snakemake-executor-plugin-slurm as a cluster user would. Run as root (it starts daemons and
# writes /etc/slurm):
#
#     workflow/slurm/local-cluster.sh up       # install what is missing, start munge, MariaDB, slurmdbd, slurmctld, slurmd
#     workflow/slurm/local-cluster.sh status   # the daemons, sinfo and squeue; exit 0 only if all are up
#     workflow/slurm/local-cluster.sh smoke    # up, the smoke DAG through SLURM, checked against sacct, then `resume`
#     workflow/slurm/local-cluster.sh resume   # up, then a training job scancel-ed mid-run must resume to the same metrics
#     workflow/slurm/local-cluster.sh down     # cancel the jobs, stop the daemons, remove the files `up` wrote
#     workflow/slurm/local-cluster.sh purge    # down, then remove the Debian packages `up` installed
#
# One node with this machine's cores and memory (as `slurmd -C` measures them), one partition
# (`local`), one account (`clars`). Accounting is on (slurmdbd on a private MariaDB), as at most
# sites: the pre-flight checks the account against it, `smoke` checks from SLURM's own records
# which jobs ran, and the plugin's sacct status query can be tried here (the slurm profile uses
# squeue, and says why). Jobs run at the nice value of whoever submits them
# (PropagatePrioProcess), so `nice -n 19 workflow/slurm/local-cluster.sh smoke` keeps a busy
# machine's other work first.
set -euo pipefail
cd "$(dirname "$0")/../.."

STATE=/var/lib/clars-slurm                 # every daemon's state, logs and pid files; removed by down
INSTALLED=/var/lib/clars-slurm.installed   # packages up installed (for purge); kept by down
CONF=/etc/slurm/slurm.conf
DBD_CONF=/etc/slurm/slurmdbd.conf
MARK="# written by workflow/slurm/local-cluster.sh"  # down removes only configs that carry it
PACKAGES=(munge slurmctld slurmd slurm-client slurmdbd mariadb-server)
PARTITION=local
ACCOUNT=clars
DB_PORT=3307                               # a private MariaDB beside any the machine runs on 3306
DB_SOCKET=$STATE/mysql/mysqld.sock
PYTHON=${CLARS_PYTHON:-.venv/bin/python}   # the project's environment, with the [slurm] extra
SMOKE=build/slurm-smoke                    # the smoke DAG's results: beside the local smoke's build/smoke
RESUME=build/slurm-resume

die() { echo "local-cluster.sh: $*" >&2; exit 2; }
say() { echo "local-cluster.sh: $*"; }

# wait_for SECONDS WHAT COMMAND...: retry COMMAND once a second; fail naming WHAT and its log.
wait_for() {
    local seconds=$1 what=$2; shift 2
    local deadline=$((SECONDS + seconds))
    until "$@" > /dev/null 2>&1; do
        ((SECONDS < deadline)) || die "$what did not come up within ${seconds} s (see $STATE/log/)"
        sleep 1
    done
}

alive() { [[ -f $STATE/$1.pid ]] && kill -0 "$(cat "$STATE/$1.pid")" 2> /dev/null; }

install_packages() {
    local missing=()
    for p in "${PACKAGES[@]}"; do
        dpkg-query -W -f='${Status}' "$p" 2> /dev/null | grep -q "install ok installed" || missing+=("$p")
    done
    ((${#missing[@]})) || return 0
    say "installing ${missing[*]}"
    apt-get update -q > /dev/null
    DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends "${missing[@]}" > /dev/null
    printf '%s\n' "${missing[@]}" >> "$INSTALLED"
}

write_configs() {
    for f in "$CONF" "$DBD_CONF"; do
        [[ ! -e $f ]] || grep -qxF "$MARK" "$f" || die "$f exists and is not ours: this machine already has a SLURM"
    done
    mkdir -p "$STATE"/{log,ctld,spool,mysql} /etc/slurm
    local host node
    host=$(hostname -s)
    node=$(slurmd -C | head -1)  # "NodeName=... CPUs=... RealMemory=...": this machine as slurmd sees it
    cat > "$CONF" << EOF
$MARK
ClusterName=clars
SlurmctldHost=$host
SlurmUser=root
AuthType=auth/munge
StateSaveLocation=$STATE/ctld
SlurmdSpoolDir=$STATE/spool
SlurmctldPidFile=$STATE/slurmctld.pid
SlurmdPidFile=$STATE/slurmd.pid
SlurmctldLogFile=$STATE/log/slurmctld.log
SlurmdLogFile=$STATE/log/slurmd.log
# No cgroups: this may be a container; processes are tracked by their parent ids.
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/linux
# Sample every 2 s: the smoke's jobs take seconds, and an unsampled job has no MaxRSS.
JobAcctGatherFrequency=2
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
DefMemPerCPU=1000
ReturnToService=2
MpiDefault=none
PropagatePrioProcess=1
AccountingStorageType=accounting_storage/slurmdbd
AccountingStorageHost=$host
AccountingStorageEnforce=associations
AccountingStoreFlags=job_comment
KillWait=10
MinJobAge=300
$node State=UNKNOWN
PartitionName=$PARTITION Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF
    if [[ ! -f $DBD_CONF ]]; then  # keep the password of an earlier up: the database has it
        (umask 077 && cat > "$DBD_CONF" << EOF
$MARK
AuthType=auth/munge
DbdHost=$host
SlurmUser=root
PidFile=$STATE/slurmdbd.pid
LogFile=$STATE/log/slurmdbd.log
StorageType=accounting_storage/mysql
StorageHost=127.0.0.1
StoragePort=$DB_PORT
StorageUser=slurm
StoragePass=$(head -c 18 /dev/urandom | base64 | tr -d '/+=')
StorageLoc=slurm_acct_db
EOF
        )
    fi
}

sql() { mariadb --no-defaults --socket="$DB_SOCKET" -u root -e "$1"; }

start_munge() {
    alive munged && return 0
    [[ -d /run/munge ]] || { install -d -o munge -g munge /run/munge && touch "$STATE/made-run-munge"; }
    runuser -u munge -- /usr/sbin/munged --pid-file=/run/munge/munged.pid
    cp /run/munge/munged.pid "$STATE/munged.pid"
    wait_for 30 munged munge -n
}

start_mariadb() {
    alive mariadbd && return 0
    if [[ ! -d $STATE/mysql/mysql ]]; then
        mariadb-install-db --no-defaults --user=root --datadir="$STATE/mysql" --skip-test-db \
            > "$STATE/log/mariadb-install.log" 2>&1
    fi
    setsid mariadbd --no-defaults --user=root --datadir="$STATE/mysql" --socket="$DB_SOCKET" \
        --bind-address=127.0.0.1 --port=$DB_PORT --pid-file="$STATE/mariadbd.pid" \
        --log-error="$STATE/log/mariadb.log" --innodb-lock-wait-timeout=900 < /dev/null > /dev/null 2>&1 &
    wait_for 120 MariaDB mariadb-admin --no-defaults --socket="$DB_SOCKET" -u root ping
    local pass
    pass=$(sed -n 's/^StoragePass=//p' "$DBD_CONF")
    for h in localhost 127.0.0.1; do
        sql "CREATE USER IF NOT EXISTS 'slurm'@'$h' IDENTIFIED BY '$pass';
             GRANT ALL ON slurm_acct_db.* TO 'slurm'@'$h';"
    done
}

start_slurm() {
    alive slurmdbd || slurmdbd
    wait_for 60 slurmdbd sacctmgr -n list cluster
    sacctmgr -n -P list cluster format=cluster | grep -qx clars || sacctmgr -i add cluster clars > /dev/null
    alive slurmctld || slurmctld
    wait_for 60 slurmctld scontrol ping
    alive slurmd || slurmd
    wait_for 60 "the node" bash -c "sinfo -h -o %T | grep -qx idle"
    sacctmgr -n -P list account format=account | grep -qx $ACCOUNT \
        || sacctmgr -i add account $ACCOUNT Description="CLARS pipeline" Organization=clars > /dev/null
    sacctmgr -n -P list associations user=root format=account | grep -qx $ACCOUNT \
        || sacctmgr -i add user root Account=$ACCOUNT > /dev/null
}

up() {
    ((EUID == 0)) || die "run as root: it installs packages, starts daemons and writes /etc/slurm"
    install_packages
    write_configs
    start_munge
    start_mariadb
    start_slurm
    say "up: $(sinfo -h -o '%P %D node(s) %c CPUs %m MB %T'), account $ACCOUNT"
}

stop() {  # stop NAME: TERM, then KILL after 30 s
    alive "$1" || return 0
    local pid
    pid=$(cat "$STATE/$1.pid")
    kill "$pid"
    for _ in $(seq 30); do kill -0 "$pid" 2> /dev/null || return 0; sleep 1; done
    kill -9 "$pid" 2> /dev/null || true
}

down() {
    ((EUID == 0)) || die "run as root"
    if alive slurmctld; then  # cancel what is left, so no job outlives its node
        scancel --full --user=root 2> /dev/null || true
        for _ in $(seq 60); do [[ -z $(squeue -h -o %i 2> /dev/null) ]] && break; sleep 1; done
    fi
    for d in slurmd slurmctld slurmdbd mariadbd munged; do stop $d; done
    [[ ! -f $STATE/made-run-munge ]] || rm -rf /run/munge
    for f in "$CONF" "$DBD_CONF"; do
        [[ ! -f $f ]] || ! grep -qxF "$MARK" "$f" || rm -f "$f"
    done
    rm -rf "$STATE"
    say "down: daemons stopped, $STATE and our /etc/slurm files removed"
}

purge() {
    down
    [[ -f $INSTALLED ]] || { say "purge: up installed no packages"; return 0; }
    local packages
    packages=$(sort -u "$INSTALLED")
    # shellcheck disable=SC2086  # one word per package
    DEBIAN_FRONTEND=noninteractive apt-get purge -y -q $packages > /dev/null
    DEBIAN_FRONTEND=noninteractive apt-get autoremove -y -q --purge > /dev/null
    # MariaDB's purge keeps the system database, its runtime folder and debian.cnf that its
    # install made; up installed it, so no MariaDB was here before. /etc/mysql goes only if no
    # package left on the machine owns it.
    if grep -qx mariadb-server "$INSTALLED"; then
        rm -rf /var/lib/mysql /run/mysqld
        dpkg -S /etc/mysql > /dev/null 2>&1 || rm -rf /etc/mysql
    fi
    rm -f "$INSTALLED"
    say "purge: removed" $packages
}

status() {
    local ok=0
    for d in munged mariadbd slurmdbd slurmctld slurmd; do
        if alive $d; then echo "$d: running (pid $(cat "$STATE/$d.pid"))"; else echo "$d: not running"; ok=1; fi
    done
    ((ok == 0)) || return 1
    sinfo
    squeue
}

smoke() {
    up
    rm -rf "$SMOKE"
    local args=(--workflow-profile workflow/profiles/smoke --config "results_dir=$SMOKE/results" "figures_dir=$SMOKE/figures")
    # The plugin first asks after a job 40 s after submitting it, which is kind to a shared
    # controller; this one is ours, and the smoke's jobs take seconds.
    local fast=(--slurm-init-seconds-before-status-checks 10)
    local expected start t0
    # The DAG's jobs less those Snakemake runs itself: the target rule `all` (it has no command)
    # and the local rule `run_config` (it writes one small file per configuration).
    expected=$("$PYTHON" -m snakemake -n "${args[@]}" 2>&1 \
        | awk '$1 == "total" {t = $2} $1 == "all" {a = $2} $1 == "run_config" {r = $2} END {print t - a - r}')
    [[ $expected =~ ^[0-9]+$ ]] || die "smoke: the dry run found no jobs"
    start=$(date +%Y-%m-%dT%H:%M:%S)
    t0=$SECONDS
    SBATCH_ACCOUNT=$ACCOUNT SBATCH_PARTITION=$PARTITION timeout 2700 "$PYTHON" workflow/slurm/run.py "${args[@]}" "${fast[@]}" \
        || die "smoke: the DAG through SLURM failed (or ran past 45 min)"
    local wall=$((SECONDS - t0))
    # SLURM's own account of what ran: one job per DAG job, every one COMPLETED with exit 0.
    local jobs
    jobs=$(sacct -n -X -P -S "$start" -E now -A $ACCOUNT -o JobID,State,ExitCode,Elapsed,Comment)
    echo "$jobs" > "$SMOKE/sacct.txt"
    local n_done n_all
    n_all=$(grep -c . <<< "$jobs" || true)
    n_done=$(grep -c '|COMPLETED|0:0|' <<< "$jobs" || true)
    ((n_all == expected && n_done == expected)) \
        || die "smoke: sacct accounts for $n_all jobs, $n_done completed; the DAG has $expected (see $SMOKE/sacct.txt)"
    say "smoke: $expected jobs ran through SLURM, all COMPLETED per sacct, in ${wall} s of wall time"
    per_rule "$start"
    resume
}

# What each rule's jobs cost, from SLURM's accounting since START: the largest elapsed time of a
# job, and the largest memory of a job as the sum of its steps' peaks (the batch step holds
# Snakemake's job-side process, the next one the rule's command): what the slurm profile's
# resources are sized from.
per_rule() {
    sacct -n -P -S "$1" -E now -A $ACCOUNT -o JobID,ElapsedRaw,MaxRSS,Comment | awk -F'|' '
        function mb(rss) { return rss ~ /K$/ ? rss / 1024 : rss ~ /M$/ ? rss + 0 : rss ~ /G$/ ? rss * 1024 : rss / 1048576 }
        { split($1, id, "."); job = id[1] }
        $4 != "" { rule = $4; sub(/^rule_/, "", rule); sub(/_wildcards.*/, "", rule); of[job] = rule
                   n[rule]++; if ($2 > secs[rule]) secs[rule] = $2 }
        $3 != "" { rss[job] += mb($3) }
        END { for (j in of) if (rss[j] > mem[of[j]]) mem[of[j]] = rss[j]
              printf "%-18s %5s %14s %12s\n", "rule", "jobs", "max elapsed s", "max memory MB"
              for (r in n) printf "%-18s %5d %14d %12.0f\n", r, n[r], secs[r], mem[r] }'
}

resume() {
    up
    "$PYTHON" workflow/slurm/resume_check.py --results "$RESUME" --account $ACCOUNT --partition $PARTITION
}

case ${1:-} in
    up | down | purge | status | smoke | resume) "$1" ;;
    *) die "usage: workflow/slurm/local-cluster.sh up|down|status|smoke|resume|purge" ;;
esac
