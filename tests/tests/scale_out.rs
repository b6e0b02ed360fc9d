//! Sweeps beyond one process (docs/scale-out.md): three `section-service` replicas behind a real nginx with
//! the shipped `deploy/nginx/` configuration, and a sweep as a real Slurm job array.
//!
//! nginx and Slurm come from the distribution's packages; `.ci/run` installs them, starts a one-node Slurm
//! (`deploy/slurm/local-cluster.sh`) and sets `VAMFLEX_SCALE_OUT=required`, under which a missing nginx or
//! Slurm fails these tests. Without it they are skipped with a line on stderr.
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};
use test_support::{binary, nginx_binary, temp_dir, Nginx, Service};

fn required() -> bool {
    std::env::var("VAMFLEX_SCALE_OUT").as_deref() == Ok("required")
}

/// The repository's strip scene (a static solve with the trapeze law of a 40-element Q8 mesh) swept over
/// the modulus (each value a distinct section) and the tip moment (4 values).
fn write_sweep(dir: &Path, moduli: &[f64]) -> PathBuf {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
    let scene: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(root.join("scenes/strip-trapeze.json")).unwrap(),
    )
    .unwrap();
    let sweep = serde_json::json!({
        "scene": scene,
        "parameters": [
            {"name": "E", "pointer": "/bodies/0/section/mesh/materials/material/E", "values": moduli},
            {"name": "M1", "pointer": "/loads/0/moment/0", "values": [5.0, 10.0, 15.0, 20.0]}
        ],
        "combine": "product",
        "metrics": ["tip.final", "mid_k1.final", "midf_M1.final", "steps", "newton_iterations"]
    });
    std::fs::create_dir_all(dir).unwrap();
    let p = dir.join("sweep.json");
    std::fs::write(&p, sweep.to_string()).unwrap();
    p
}

fn sweep(file: &Path, out: &Path, extra: &[&str]) -> Command {
    let mut c = Command::new(binary("dynamics-engine"));
    c.arg("sweep")
        .arg(file)
        .arg("--out")
        .arg(out)
        .arg("--no-figures")
        .args(extra);
    c
}

fn run_sweep(file: &Path, out: &Path, extra: &[&str]) {
    let o = sweep(file, out, extra).output().unwrap();
    assert!(
        o.status.success(),
        "sweep {} failed: {}",
        out.display(),
        String::from_utf8_lossy(&o.stderr)
    );
}

/// sweep.csv without the columns that are not results of the physics (none here are timings, but a row's
/// `status` must be `ok`).
fn table(out: &Path) -> Vec<Vec<String>> {
    let text = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let rows: Vec<Vec<String>> = text
        .lines()
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    for r in &rows[1..] {
        assert_eq!(r[1], "ok", "run not ok: {r:?}");
    }
    rows
}

/// The sweep run in-process into `dir/in-process`: the table every other way must reproduce.
fn in_process_table(file: &Path, dir: &Path, runs: usize) -> Vec<Vec<String>> {
    let cache = dir.join("engine-cache");
    run_sweep(
        file,
        &dir.join("in-process"),
        &["--cache-dir", cache.to_str().unwrap()],
    );
    let t = table(&dir.join("in-process"));
    assert_eq!(t.len(), runs + 1, "{runs} runs and a header");
    t
}

fn analyses(replica: &Service) -> f64 {
    let text = ureq::get(format!("{}/metrics", replica.url))
        .call()
        .unwrap()
        .body_mut()
        .read_to_string()
        .unwrap();
    section_service::http::sample(&text, "vamflex_section_analyses_total").unwrap()
}

#[test]
fn a_sweep_through_nginx_analyses_each_section_once_and_survives_a_dead_replica() {
    let Some(nginx) = nginx_binary() else {
        assert!(!required(), "VAMFLEX_SCALE_OUT=required but no nginx found");
        eprintln!("skipped: no nginx (set VAMFLEX_NGINX or install nginx)");
        return;
    };
    let tmp = temp_dir("nginx");
    let dir = tmp.path();
    let svc = binary("section-service");
    let mut replicas: Vec<Service> = (0..3)
        .map(|k| Service::start(&svc, &dir.join(format!("cache{k}")), "127.0.0.1:0"))
        .collect();
    let addrs: Vec<&str> = replicas.iter().map(|r| r.addr.as_str()).collect();
    let proxy = Nginx::start(&nginx, &dir.join("nginx"), &addrs);

    let file = write_sweep(&dir.join("a"), &[1.9e11, 2.0e11, 2.1e11, 2.2e11]);
    // the same sweep in-process: the numbers every other way must reproduce
    let reference = in_process_table(&file, dir, 16);

    run_sweep(
        &file,
        &dir.join("via-nginx"),
        &["--jobs", "2", "--service", &proxy.url],
    );
    assert_eq!(
        table(&dir.join("via-nginx")),
        reference,
        "numbers through nginx"
    );
    let per_replica: Vec<f64> = replicas.iter().map(analyses).collect();
    assert_eq!(
        per_replica.iter().sum::<f64>(),
        4.0,
        "each of the 4 distinct sections analysed once across the replicas: {per_replica:?}\n{}",
        proxy.error_log()
    );

    // Kill the replica holding the most sections (4 over 3: at least 2) once the next sweep has finished its
    // first run; every run must finish with the same numbers, and the survivors analyse exactly the sections
    // the dead one held.
    let (victim, held) = per_replica
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(b.1))
        .map(|(k, n)| (k, *n))
        .unwrap();
    assert!(held >= 2.0);
    let before: f64 = per_replica.iter().sum::<f64>() - held;
    let out = dir.join("replica-killed");
    let child = sweep(&file, &out, &["--jobs", "1", "--service", &proxy.url])
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while !out.join("runs/0000/run.json").exists() {
        assert!(
            t0.elapsed() < Duration::from_secs(120),
            "first run did not finish"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    replicas[victim].kill();
    let o = child.wait_with_output().unwrap();
    assert!(
        o.status.success(),
        "sweep with a dead replica failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert_eq!(table(&out), reference, "numbers after a replica died");
    let after: f64 = replicas
        .iter()
        .enumerate()
        .filter(|(k, _)| *k != victim)
        .map(|(_, r)| analyses(r))
        .sum();
    // every run resolves its section anew, so each section of the dead replica is posted again and
    // analysed on the survivor the ring gives it, once
    assert_eq!(
        after - before,
        held,
        "the survivors re-analysed {} sections; the dead replica held {held}",
        after - before
    );
}

#[test]
fn a_sweep_as_a_slurm_job_array_gives_the_local_table() {
    let have_slurm = std::env::var_os("SLURM_CONF").is_some()
        && Command::new("sinfo")
            .arg("-h")
            .output()
            .map(|o| o.status.success())
            .unwrap_or(false);
    if !have_slurm {
        assert!(
            !required(),
            "VAMFLEX_SCALE_OUT=required but no Slurm answers (SLURM_CONF, sinfo)"
        );
        eprintln!(
            "skipped: no Slurm (run deploy/slurm/local-cluster.sh DIR and export SLURM_CONF)"
        );
        return;
    }
    let tmp = temp_dir("slurm");
    let dir = tmp.path();
    let service = Service::start(&binary("section-service"), &dir.join("svc"), "127.0.0.1:0");
    let file = write_sweep(&dir.join("s"), &[1.9e11, 2.1e11]);
    let reference = in_process_table(&file, dir, 8);

    let out = dir.join("array");
    let o = Command::new(binary("dynamics-engine"))
        .arg("sweep")
        .arg(&file)
        .arg("--out")
        .arg(&out)
        .args([
            "--no-figures",
            "--emit",
            "slurm",
            "--max-parallel",
            "2",
            "--service",
            &service.url,
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let script = std::fs::read_to_string(out.join("sweep.sbatch")).unwrap();
    assert!(script.contains("--array=0-7%2"), "{script}");
    // the shipped submit script: the array, then the collect step after it
    let o = Command::new("sh")
        .arg(out.join("submit.sh"))
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "submit.sh: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let t0 = Instant::now();
    loop {
        let q = Command::new("squeue")
            .args(["-h", "-o", "%i %T"])
            .output()
            .unwrap();
        let queued = String::from_utf8_lossy(&q.stdout).trim().to_string();
        if queued.is_empty() && out.join("sweep.csv").exists() {
            break;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(300),
            "the array did not finish in 300 s; queue: {queued}"
        );
        std::thread::sleep(Duration::from_millis(250));
    }
    assert_eq!(
        table(&out),
        reference,
        "the array's collected table against the local sweep"
    );
    let n = analyses(&service);
    assert_eq!(
        n, 2.0,
        "each of the 2 distinct sections analysed once for the 8 tasks"
    );
}
