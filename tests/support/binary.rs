//! The omnisim binary as a child process, on a free loopback port: what a user's own
//! API tests do. Shared by the restart test and the benchmarks (`#[path]` modules).
#![allow(dead_code)]

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};

pub struct ServerProcess {
    pub child: Child,
    /// `http://127.0.0.1:PORT`, from the first line the binary prints.
    pub base: String,
}

impl ServerProcess {
    /// `omnisim serve --addr 127.0.0.1:0 --db DB --workers N`, logging warnings to `stderr`.
    pub fn start(db_url: &str, workers: usize, stderr: Stdio) -> ServerProcess {
        ServerProcess::start_with(db_url, workers, stderr, &[])
    }

    /// [`ServerProcess::start`] with more flags (e.g. `--lease-s 1`).
    pub fn start_with(
        db_url: &str,
        workers: usize,
        stderr: Stdio,
        flags: &[&str],
    ) -> ServerProcess {
        let mut command = Command::new(env!("CARGO_BIN_EXE_omnisim"));
        command.args(serve_args(db_url, workers, flags));
        ServerProcess::spawn(command, stderr)
    }

    /// [`ServerProcess::start_with`] with at most `open_files` file descriptors (soft
    /// and hard limit, set by `sh -c 'ulimit -n N'` before the binary starts).
    pub fn start_limited(
        db_url: &str,
        workers: usize,
        stderr: Stdio,
        flags: &[&str],
        open_files: u64,
    ) -> ServerProcess {
        let mut command = Command::new("sh");
        command
            .arg("-c")
            .arg(format!("ulimit -n {open_files} && exec \"$0\" \"$@\""))
            .arg(env!("CARGO_BIN_EXE_omnisim"))
            .args(serve_args(db_url, workers, flags));
        ServerProcess::spawn(command, stderr)
    }

    /// Starts `command` (the binary, with `RUST_LOG=warn`) and reads its address.
    fn spawn(mut command: Command, stderr: Stdio) -> ServerProcess {
        let mut child = command
            .env("RUST_LOG", "warn")
            .stdout(Stdio::piped())
            .stderr(stderr)
            .spawn()
            .expect("the binary starts");
        let mut first = String::new();
        BufReader::new(child.stdout.take().expect("stdout is piped"))
            .read_line(&mut first)
            .expect("a first line");
        let base = first
            .trim()
            .strip_prefix("listening on ")
            .unwrap_or_else(|| panic!("first stdout line was {first:?}"))
            .to_string();
        ServerProcess { child, base }
    }

    /// The child's process id (to read `/proc/PID/status`).
    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// SIGKILL: no shutdown code runs.
    pub fn kill_9(mut self) {
        self.child.kill().expect("kill");
        self.child.wait().expect("reaped");
    }
}

/// `serve --addr 127.0.0.1:0 --db DB --workers N FLAGS...`.
fn serve_args(db_url: &str, workers: usize, flags: &[&str]) -> Vec<String> {
    let mut args: Vec<String> = ["serve", "--addr", "127.0.0.1:0", "--db", db_url]
        .iter()
        .map(|s| s.to_string())
        .collect();
    args.extend(["--workers".to_string(), workers.to_string()]);
    args.extend(flags.iter().map(|s| s.to_string()));
    args
}

impl Drop for ServerProcess {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}
