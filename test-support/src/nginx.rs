//! A real nginx in front of several `section-service` replicas, configured by the repository's own
//! `deploy/nginx/vamflex-sections.conf` (its `server` and `listen` lines rewritten to the test's ports).
use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// The nginx binary: `$VAMFLEX_NGINX`, else `/usr/sbin/nginx`, else `nginx` on PATH; `None` if none runs.
pub fn nginx_binary() -> Option<PathBuf> {
    let candidates = std::env::var_os("VAMFLEX_NGINX")
        .map(PathBuf::from)
        .into_iter()
        .chain([PathBuf::from("/usr/sbin/nginx"), PathBuf::from("nginx")]);
    candidates.into_iter().find(|p| {
        Command::new(p)
            .arg("-v")
            .stderr(Stdio::null())
            .status()
            .map(|s| s.success())
            .unwrap_or(false)
    })
}

/// A running nginx (`daemon off`), stopped on drop.
pub struct Nginx {
    child: Child,
    /// `http://127.0.0.1:PORT`, the address clients use.
    pub url: String,
    dir: PathBuf,
}

impl Nginx {
    /// Start `bin` with the shipped configuration, proxying to `replicas` (`127.0.0.1:PORT` each), with its
    /// files in `dir`; returns once the port accepts connections.
    pub fn start(bin: &Path, dir: &Path, replicas: &[&str]) -> Nginx {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
        let shipped = std::fs::read_to_string(root.join("deploy/nginx/vamflex-sections.conf"))
            .expect("deploy/nginx/vamflex-sections.conf");
        let port = TcpListener::bind("127.0.0.1:0")
            .and_then(|l| l.local_addr())
            .expect("a free port")
            .port();
        let mut conf = String::new();
        let mut servers_written = false;
        for line in shipped.lines() {
            let t = line.trim_start();
            if t.starts_with("server 127.0.0.1:") {
                // the shipped file lists three example replicas: write ours in their place, same options
                if !servers_written {
                    let opts = t.split_once(' ').unwrap().1.split_once(' ').unwrap().1;
                    for r in replicas {
                        conf.push_str(&format!("    server {r} {opts}\n"));
                    }
                    servers_written = true;
                }
            } else if t.starts_with("listen ") {
                conf.push_str(&format!("    listen 127.0.0.1:{port};\n"));
            } else {
                conf.push_str(line);
                conf.push('\n');
            }
        }
        assert!(
            servers_written,
            "no upstream servers in the shipped nginx file"
        );
        std::fs::create_dir_all(dir.join("logs")).unwrap();
        std::fs::write(dir.join("vamflex-sections.conf"), conf).unwrap();
        let d = dir.display();
        let main = format!(
            "daemon off;\nworker_processes 1;\npid {d}/nginx.pid;\nerror_log {d}/logs/error.log info;\n\
             events {{ worker_connections 256; }}\n\
             http {{\n  access_log {d}/logs/access.log;\n  client_body_temp_path {d}/body;\n  \
             proxy_temp_path {d}/proxy;\n  fastcgi_temp_path {d}/fastcgi;\n  uwsgi_temp_path {d}/uwsgi;\n  \
             scgi_temp_path {d}/scgi;\n  include {d}/vamflex-sections.conf;\n}}\n"
        );
        std::fs::write(dir.join("nginx.conf"), main).unwrap();
        let child = Command::new(bin)
            .arg("-p")
            .arg(dir)
            .arg("-c")
            .arg(dir.join("nginx.conf"))
            .stdout(Stdio::null())
            .stderr(Stdio::from(
                std::fs::File::create(dir.join("logs/stderr.log")).expect("nginx stderr file"),
            ))
            .spawn()
            .expect("starting nginx");
        let n = Nginx {
            child,
            url: format!("http://127.0.0.1:{port}"),
            dir: dir.to_path_buf(),
        };
        let t0 = Instant::now();
        while std::net::TcpStream::connect(("127.0.0.1", port)).is_err() {
            assert!(
                t0.elapsed() < Duration::from_secs(10),
                "nginx did not listen on {port}: {}",
                n.error_log()
            );
            std::thread::sleep(Duration::from_millis(20));
        }
        n
    }

    /// nginx's error log so far (and what it wrote on stderr before opening it).
    pub fn error_log(&self) -> String {
        let read =
            |f: &str| std::fs::read_to_string(self.dir.join("logs").join(f)).unwrap_or_default();
        read("stderr.log") + &read("error.log")
    }
}

impl Drop for Nginx {
    /// SIGTERM, so that the master stops its worker (a SIGKILLed master leaves the worker running, holding
    /// the port); SIGKILL if it has not exited within 5 s.
    fn drop(&mut self) {
        let _ = Command::new("kill")
            .args(["-TERM", &self.child.id().to_string()])
            .status();
        let t0 = Instant::now();
        while t0.elapsed() < Duration::from_secs(5) {
            if let Ok(Some(_)) = self.child.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}
