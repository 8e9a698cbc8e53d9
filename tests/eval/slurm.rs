//! `scripts/slurm-sweep.sh` on a real Slurm: a one-node cluster on
//! localhost (Debian's slurmctld, slurmd and munge 22.05, installed by
//! `scripts/setup.sh`) with its own key, configuration, ports and state
//! under a temporary folder, a small sweep submitted through the script,
//! and the merged results compared byte for byte with a one-process run.
//!
//! Where the packages are missing the test prints why and passes without
//! running; `.ci/run` sets `BLIMPSIM_REQUIRE_SLURM=1`, which turns that
//! into a failure. The daemons run in the foreground as children of the
//! test and are stopped when it ends, pass or fail (the guard's `Drop`
//! runs while a failed assertion unwinds).

use crate::common::blimpsim;
use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

const DAEMONS: [&str; 4] = ["munged", "mungekey", "slurmctld", "slurmd"];
const CLIENTS: [&str; 5] = ["sbatch", "scontrol", "sinfo", "squeue", "scancel"];

/// The sweep: two base controllers x two winds x two trials of random
/// waypoints (8 short flights), so two shards each fly several.
const SWEEP: &str = r#"
name = "slurm-small"
protocol = "paper"
trajectory = "random"
trials = 2
base_seed = 11
wind_mps = [0, 0.5]

[[controllers]]
name = "H-infinity"
kind = "hinf"

[[controllers]]
name = "PID"
kind = "pid"
"#;

/// A program on PATH or in the sbin folders (a non-root PATH may lack them).
fn find(program: &str) -> Option<PathBuf> {
    let path = std::env::var_os("PATH").unwrap_or_default();
    std::env::split_paths(&path)
        .chain(["/usr/sbin", "/sbin", "/usr/bin"].map(PathBuf::from))
        .map(|d| d.join(program))
        .find(|p| p.is_file())
}

/// A free TCP port on the loopback interface (another cluster on this
/// machine, say another developer's test, gets other ports).
fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port()
}

fn short_hostname() -> String {
    let h = std::fs::read_to_string("/proc/sys/kernel/hostname").expect("the hostname");
    h.trim().split('.').next().unwrap().to_string()
}

/// The one-node cluster; dropping it cancels its jobs and stops its daemons.
struct Cluster {
    dir: PathBuf,
    conf: PathBuf,
    bin: std::collections::HashMap<&'static str, PathBuf>,
    /// Started daemons, stopped in reverse order.
    daemons: Vec<(&'static str, Child)>,
}

impl Cluster {
    fn command(&self, program: &'static str) -> Command {
        let mut c = Command::new(&self.bin[program]);
        c.env("SLURM_CONF", &self.conf);
        c
    }

    fn spawn(&mut self, name: &'static str, args: &[&str]) {
        let log = std::fs::File::create(self.dir.join(format!("{name}.out"))).unwrap();
        let child = Command::new(&self.bin[name])
            .args(args)
            .env("SLURM_CONF", &self.conf)
            .stdin(Stdio::null())
            .stdout(log.try_clone().unwrap())
            .stderr(log)
            .spawn()
            .unwrap_or_else(|e| panic!("starting {name}: {e}"));
        self.daemons.push((name, child));
    }

    fn output(&self, program: &'static str, args: &[&str]) -> String {
        let out = self.command(program).args(args).output().unwrap();
        String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr)
    }

    /// The daemons' own output and the tail of each job log, for a failure message.
    fn diagnostics(&self, out: &Path) -> String {
        let mut s = String::new();
        for name in ["munged", "slurmctld", "slurmd"] {
            let text = std::fs::read_to_string(self.dir.join(format!("{name}.out"))).unwrap_or_default();
            let tail: Vec<&str> = text.lines().rev().take(15).collect();
            s += &format!("--- {name} (last lines)\n{}\n", tail.into_iter().rev().collect::<Vec<_>>().join("\n"));
        }
        if let Ok(entries) = std::fs::read_dir(out.join("logs")) {
            for e in entries.flatten() {
                s +=
                    &format!("--- {}\n{}\n", e.path().display(), std::fs::read_to_string(e.path()).unwrap_or_default());
            }
        }
        s + &format!("--- squeue\n{}", self.output("squeue", &["-a"]))
    }

    /// JobState of a job ("COMPLETED", "PENDING", ...; for an array, its
    /// tasks' states joined).
    fn job_state(&self, id: &str) -> String {
        let text = self.output("scontrol", &["show", "job", "-o", id]);
        let states: Vec<&str> = text.split_whitespace().filter_map(|w| w.strip_prefix("JobState=")).collect::<Vec<_>>();
        if states.is_empty() {
            format!("unknown ({})", text.trim())
        } else {
            states.join(",")
        }
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        // Jobs first: their processes belong to slurmstepd, not to slurmd.
        let jobs = self.output("squeue", &["-h", "-o", "%A"]);
        let ids: Vec<&str> = jobs.split_whitespace().filter(|w| w.chars().all(|c| c.is_ascii_digit())).collect();
        if !ids.is_empty() {
            let _ = self.command("scancel").args(&ids).status();
            let start = Instant::now();
            while start.elapsed() < Duration::from_secs(15) && !self.output("squeue", &["-h"]).trim().is_empty() {
                std::thread::sleep(Duration::from_millis(250));
            }
        }
        while let Some((name, mut child)) = self.daemons.pop() {
            let _ = Command::new("kill").args(["-TERM", &child.id().to_string()]).status();
            let start = Instant::now();
            while child.try_wait().ok().flatten().is_none() && start.elapsed() < Duration::from_secs(10) {
                std::thread::sleep(Duration::from_millis(100));
            }
            if child.try_wait().ok().flatten().is_none() {
                eprintln!("slurm test: {name} did not stop on SIGTERM; killing it");
                let _ = child.kill();
                let _ = child.wait();
            }
        }
    }
}

/// Writes the key, the configuration and the state folders, starts munged,
/// slurmctld and slurmd, and waits for the node to come up idle.
fn start_cluster(dir: &Path, bin: std::collections::HashMap<&'static str, PathBuf>) -> Cluster {
    let p = |name: &str| dir.join(name).display().to_string();
    for d in ["spool", "state"] {
        std::fs::create_dir_all(dir.join(d)).unwrap();
    }
    // munged refuses a key anyone else can read; mungekey writes it 0600.
    let key = dir.join("munge.key");
    let made = Command::new(&bin["mungekey"]).arg("--create").arg(format!("--keyfile={}", key.display())).output();
    assert!(made.as_ref().is_ok_and(|o| o.status.success()), "mungekey: {made:?}");
    let host = short_hostname();
    let (ctld_port, slurmd_port) = (free_port(), free_port());
    let conf = dir.join("slurm.conf");
    let user = String::from_utf8(Command::new("id").arg("-un").output().unwrap().stdout).unwrap();
    let user = user.trim();
    std::fs::write(
        &conf,
        format!(
            "# A one-node test cluster (tests/eval/slurm.rs); nothing outside this folder.\n\
             ClusterName=blimpsimtest\n\
             SlurmctldHost={host}(127.0.0.1)\n\
             SlurmctldPort={ctld_port}\n\
             SlurmdPort={slurmd_port}\n\
             SlurmUser={user}\n\
             SlurmdUser={user}\n\
             AuthType=auth/munge\n\
             CredType=cred/munge\n\
             AuthInfo=socket={socket}\n\
             StateSaveLocation={state}\n\
             SlurmdSpoolDir={spool}\n\
             SlurmctldPidFile={ctld_pid}\n\
             SlurmdPidFile={slurmd_pid}\n\
             # No cgroups and no systemd in a container: track job processes through /proc.\n\
             ProctrackType=proctrack/linuxproc\n\
             TaskPlugin=task/none\n\
             JobAcctGatherType=jobacct_gather/none\n\
             AccountingStorageType=accounting_storage/none\n\
             JobCompType=jobcomp/none\n\
             SelectType=select/cons_tres\n\
             SelectTypeParameters=CR_CPU\n\
             SchedulerType=sched/builtin\n\
             MpiDefault=none\n\
             ReturnToService=2\n\
             # The node declares 2 CPUs whatever the machine has.\n\
             SlurmdParameters=config_overrides\n\
             MinJobAge=600\n\
             MailProg=/bin/true\n\
             NodeName={host} NodeAddr=127.0.0.1 CPUs=2 State=UNKNOWN\n\
             PartitionName=test Nodes=ALL Default=YES MaxTime=INFINITE State=UP\n",
            socket = p("munge.socket"),
            state = p("state"),
            spool = p("spool"),
            ctld_pid = p("slurmctld.pid"),
            slurmd_pid = p("slurmd.pid"),
        ),
    )
    .unwrap();
    let mut c = Cluster { dir: dir.to_path_buf(), conf: conf.clone(), bin, daemons: Vec::new() };
    let conf_s = conf.display().to_string();
    let socket = p("munge.socket");
    // --force: munged as root (the CI container) and with its socket in a private folder.
    c.spawn(
        "munged",
        &[
            "--foreground",
            "--force",
            &format!("--key-file={}", key.display()),
            &format!("--socket={socket}"),
            &format!("--pid-file={}", p("munged.pid")),
            &format!("--log-file={}", p("munged.log")),
            &format!("--seed-file={}", p("munged.seed")),
        ],
    );
    let start = Instant::now();
    while !Path::new(&socket).exists() {
        assert!(start.elapsed() < Duration::from_secs(20), "munged did not create its socket\n{}", c.diagnostics(dir));
        std::thread::sleep(Duration::from_millis(100));
    }
    c.spawn("slurmctld", &["-D", "-f", &conf_s]);
    c.spawn("slurmd", &["-D", "-f", &conf_s, "-N", &host]);
    let start = Instant::now();
    loop {
        let state = c.output("sinfo", &["-h", "-o", "%T"]);
        if state.trim() == "idle" {
            break;
        }
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "the node did not come up idle in 60 s (sinfo: {state:?})\n{}",
            c.diagnostics(dir)
        );
        std::thread::sleep(Duration::from_millis(250));
    }
    c
}

/// Every file under `dir`, relative, sorted.
fn files(dir: &Path) -> Vec<PathBuf> {
    fn walk(root: &Path, d: &Path, out: &mut Vec<PathBuf>) {
        for e in std::fs::read_dir(d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                walk(root, &p, out);
            } else {
                out.push(p.strip_prefix(root).unwrap().to_path_buf());
            }
        }
    }
    let mut out = Vec::new();
    walk(dir, dir, &mut out);
    out.sort();
    out
}

#[test]
fn slurm_sweep_script_on_a_one_node_cluster_equals_one_process() {
    let missing: Vec<&str> = DAEMONS.iter().chain(CLIENTS.iter()).copied().filter(|p| find(p).is_none()).collect();
    if !missing.is_empty() {
        let why = format!(
            "slurm test NOT RUN: {} not installed (Debian packages slurmctld, slurmd, slurm-client, munge; \
             `sudo scripts/setup.sh` installs them)",
            missing.join(", ")
        );
        assert!(std::env::var_os("BLIMPSIM_REQUIRE_SLURM").is_none(), "{why}, and BLIMPSIM_REQUIRE_SLURM is set");
        eprintln!("{why}");
        return;
    }
    let bin = DAEMONS.iter().chain(CLIENTS.iter()).map(|&p| (p, find(p).unwrap())).collect();
    let t0 = Instant::now();
    // Under the system temporary folder, not target/: munged checks that no
    // folder above its key and socket is writable by others (/tmp's sticky
    // bit is allowed), and a socket path must stay under 108 bytes.
    let stamp = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap().as_nanos();
    let dir = std::env::temp_dir().join(format!("blimpsim-slurm-{}-{stamp}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cluster = start_cluster(&dir, bin);
    let up_s = t0.elapsed().as_secs_f64();

    let config = dir.join("sweep.toml");
    std::fs::write(&config, SWEEP).unwrap();
    let out = dir.join("out");
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/slurm-sweep.sh");
    let version = cluster.output("sbatch", &["-V"]);
    eprintln!("slurm test: {} up in {up_s:.1} s, cluster in {}", version.trim(), dir.display());
    let run = Command::new("bash")
        .arg(&script)
        .arg(&config)
        .arg(&out)
        .args(["2", "1"])
        .env("SLURM_CONF", &cluster.conf)
        .env("BLIMPSIM", env!("CARGO_BIN_EXE_blimpsim"))
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(run.status.success(), "slurm-sweep.sh failed: {stdout}\n{}", String::from_utf8_lossy(&run.stderr));
    // "submitted: train 1, shards 2 (1-2), merge 3; results in ..."
    let merge_id = stdout
        .split("merge ")
        .nth(1)
        .and_then(|s| s.split(';').next())
        .map(str::trim)
        .unwrap_or_else(|| panic!("no merge job id in: {stdout}"))
        .to_string();

    let start = Instant::now();
    loop {
        let state = cluster.job_state(&merge_id);
        if state == "COMPLETED" {
            break;
        }
        let waiting = state.split(',').all(|s| matches!(s, "PENDING" | "RUNNING" | "CONFIGURING" | "COMPLETING"));
        assert!(
            waiting && start.elapsed() < Duration::from_secs(300),
            "merge job {merge_id} is {state} after {:.0} s\n{}",
            start.elapsed().as_secs_f64(),
            cluster.diagnostics(&out)
        );
        std::thread::sleep(Duration::from_millis(250));
    }
    let cluster_s = start.elapsed().as_secs_f64();

    // The same sweep in one process.
    let one = dir.join("one");
    let single = blimpsim().arg("sweep").arg(&config).arg("--out").arg(&one).output().unwrap();
    assert!(single.status.success(), "{}", String::from_utf8_lossy(&single.stderr));
    let merged = out.join("merged");
    let (a, b) = (files(&one), files(&merged));
    assert_eq!(a, b, "the merge and the one-process run wrote different files");
    assert!(a.iter().any(|f| f.ends_with("results.csv")) && a.len() > 3, "{a:?}");
    for f in &a {
        let (x, y) = (std::fs::read(one.join(f)).unwrap(), std::fs::read(merged.join(f)).unwrap());
        assert!(x == y, "{} differs between the cluster's merge and one process", f.display());
    }
    let rows = std::fs::read_to_string(merged.join("results.csv")).unwrap().lines().count() - 1;
    assert_eq!(rows, 8, "every trial once");
    // Both shards really ran as array tasks and wrote their halves.
    for i in 1..=2 {
        let n = std::fs::read_to_string(out.join(format!("shard-{i}/results.csv"))).unwrap().lines().count() - 1;
        assert_eq!(n, 4, "shard {i}");
    }
    drop(cluster);
    eprintln!(
        "slurm test: cluster up {up_s:.1} s, submit to merged {cluster_s:.1} s, total {:.1} s",
        t0.elapsed().as_secs_f64()
    );
    let _ = std::fs::remove_dir_all(&dir);
}
