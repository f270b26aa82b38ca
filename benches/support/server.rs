//! A server for the benches: a real `Application` on a loopback port, its own SQLite file
//! in a temporary directory, run on a runtime of its own thread; stopped and joined on
//! drop. Shared by `benches/service.rs` and `benches/sweeps.rs` (`#[path]`-included:
//! Cargo does not take a folder without `main.rs` as a bench target).

use omnisim::config::ServeConfig;
use omnisim::startup::Application;

pub struct Server {
    pub base: String,
    /// The simulation workers it runs (the sweep bench's baseline divides by it).
    #[allow(dead_code)] // each bench includes this file on its own; service does not read it
    pub workers: usize,
    /// Its SQLite file (the store bench watches the WAL beside it).
    #[allow(dead_code)]
    pub db: std::path::PathBuf,
    shutdown: Option<tokio::sync::oneshot::Sender<()>>,
    thread: Option<std::thread::JoinHandle<()>>,
    _dir: tempfile::TempDir,
}

impl Server {
    /// A server of `ServeConfig::local` as `configure` changes it.
    pub fn start(configure: impl FnOnce(&mut ServeConfig)) -> Server {
        let dir = tempfile::tempdir().unwrap();
        let url = format!("sqlite://{}", dir.path().join("bench.db").display());
        Server::start_in(dir, url, configure)
    }

    /// The same on the store at `url` (kept when the server stops).
    #[allow(dead_code)]
    pub fn start_on(url: String, configure: impl FnOnce(&mut ServeConfig)) -> Server {
        Server::start_in(tempfile::tempdir().unwrap(), url, configure)
    }

    fn start_in(
        dir: tempfile::TempDir,
        url: String,
        configure: impl FnOnce(&mut ServeConfig),
    ) -> Server {
        let db = omnisim::db::file_of(&url).unwrap().unwrap_or_default();
        let mut config = ServeConfig::local(url);
        configure(&mut config);
        let workers = config.worker_count();
        let (addr_tx, addr_rx) = std::sync::mpsc::channel();
        let (shutdown_tx, shutdown_rx) = tokio::sync::oneshot::channel::<()>();
        let thread = std::thread::spawn(move || {
            let runtime = tokio::runtime::Builder::new_multi_thread()
                .enable_all()
                .build()
                .unwrap();
            runtime.block_on(async move {
                let app = Application::build(config).await.unwrap();
                addr_tx.send(app.local_addr()).unwrap();
                app.run_until(async {
                    let _ = shutdown_rx.await;
                })
                .await
                .unwrap();
            });
        });
        let addr = addr_rx.recv().unwrap();
        Server {
            base: format!("http://{addr}"),
            workers,
            db,
            shutdown: Some(shutdown_tx),
            thread: Some(thread),
            _dir: dir,
        }
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        if let Some(tx) = self.shutdown.take() {
            let _ = tx.send(());
        }
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}
