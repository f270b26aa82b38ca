//! Issue 16, the store: one server per SQLite file (a second is refused and told who
//! holds it), a damaged file refused at start with a way to recover, and `omnisim
//! backup` / `omnisim restore` round-tripping a store, online for the backup.

use crate::common;

use std::process::Command;
use std::time::Duration;

use common::*;
use omnisim::config::ServeConfig;
use omnisim::startup::Application;

fn omnisim() -> Command {
    Command::new(env!("CARGO_BIN_EXE_omnisim"))
}

#[tokio::test]
async fn sqlite_only_a_second_server_on_the_same_store_is_refused_and_told_the_holder() {
    common::sqlite_only("the lock file of a SQLite store; instances share PostgreSQL");
    let app = spawn_app();
    let second = Application::build(ServeConfig::local(app.db_url.clone())).await;
    let message = format!("{:#}", second.err().expect("the second server is refused"));
    assert!(
        message.contains("in use by another omnisim process"),
        "{message}"
    );
    assert!(
        message.contains(&format!("pid {}", std::process::id())),
        "{message}"
    );
    assert!(
        message.contains(&app.base),
        "names the holder's address: {message}"
    );
    // The refused server touched nothing: the first still serves.
    assert_eq!(app.get("/api/health").await.status, 200);
    // The binary says the same and exits non-zero.
    let out = omnisim()
        .args(["serve", "--addr", "127.0.0.1:0", "--db", &app.db_url])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("in use by another omnisim process"),
        "{stderr}"
    );
}

#[tokio::test]
async fn the_lock_is_released_when_a_server_stops() {
    let dir = tempfile::tempdir().unwrap();
    let db = format!("sqlite://{}", dir.path().join("s.db").display());
    for _ in 0..2 {
        let app = Application::build(ServeConfig::local(db.clone()))
            .await
            .expect("starts: the previous one has stopped");
        app.run_until(async {}).await.unwrap();
    }
    // A server built but never run releases it too.
    drop(
        Application::build(ServeConfig::local(db.clone()))
            .await
            .unwrap(),
    );
    drop(Application::build(ServeConfig::local(db)).await.unwrap());
}

#[tokio::test]
async fn in_memory_stores_are_not_locked() {
    let a = Application::build(ServeConfig::local("sqlite::memory:"))
        .await
        .unwrap();
    let b = Application::build(ServeConfig::local("sqlite::memory:"))
        .await
        .expect("two in-memory servers are two stores");
    drop((a, b));
}

#[tokio::test]
async fn a_damaged_store_is_refused_at_start_with_how_to_recover() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("broken.db");
    let db = format!("sqlite://{}", path.display());
    {
        // A real store with some data, stopped cleanly.
        let app = Application::build(ServeConfig::local(db.clone()))
            .await
            .unwrap();
        app.run_until(async {}).await.unwrap();
    }
    let pool = sqlx::SqlitePool::connect(&db).await.unwrap();
    sqlx::query("CREATE TABLE filler (x BLOB)")
        .execute(&pool)
        .await
        .unwrap();
    for _ in 0..50 {
        sqlx::query("INSERT INTO filler VALUES (randomblob(3000))")
            .execute(&pool)
            .await
            .unwrap();
    }
    sqlx::query("PRAGMA wal_checkpoint(TRUNCATE)")
        .execute(&pool)
        .await
        .unwrap();
    let page_size: i64 = sqlx::query_scalar("PRAGMA page_size")
        .fetch_one(&pool)
        .await
        .unwrap();
    let root: i64 = sqlx::query_scalar("SELECT rootpage FROM sqlite_master WHERE name = 'filler'")
        .fetch_one(&pool)
        .await
        .unwrap();
    pool.close().await;
    // Overwrite the filler table's root page (a b-tree page) with garbage.
    let mut bytes = std::fs::read(&path).unwrap();
    let start = ((root - 1) * page_size) as usize;
    for (i, b) in bytes[start..start + page_size as usize]
        .iter_mut()
        .enumerate()
    {
        *b = (i * 37 % 251) as u8;
    }
    std::fs::write(&path, &bytes).unwrap();
    let refused = Application::build(ServeConfig::local(db.clone())).await;
    let message = format!("{:#}", refused.err().expect("a damaged store is refused"));
    assert!(
        message.contains("damaged") || message.contains("malformed"),
        "{message}"
    );
    assert!(message.contains("omnisim restore"), "{message}");

    // A file that is not a database at all: the same hint.
    let junk = dir.path().join("junk.db");
    std::fs::write(&junk, vec![0x5a; 8192]).unwrap();
    let refused =
        Application::build(ServeConfig::local(format!("sqlite://{}", junk.display()))).await;
    let message = format!("{:#}", refused.err().expect("junk is refused"));
    assert!(message.contains("omnisim restore"), "{message}");
}

#[tokio::test]
async fn sqlite_only_backup_while_serving_then_restore_gives_the_same_runs_back() {
    common::sqlite_only("omnisim backup/restore copy a SQLite file; PostgreSQL has pg_dump");
    let app = spawn_app();
    let id = app.done_scenario_run("paperC-omni-square", 100.0).await;
    let before = app.get(&format!("/api/runs/{id}")).await.text;
    let series_before = app
        .get(&format!("/api/runs/{id}/series?format=csv"))
        .await
        .text;
    let dir = tempfile::tempdir().unwrap();
    let backup = dir.path().join("omnisim-backup.db");
    // Online: the server keeps running and holding its lock.
    let out = omnisim()
        .args(["backup"])
        .arg(&backup)
        .args(["--db", &app.db_url])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("backed up"));
    assert!(backup.is_file());
    // A second backup to the same name is refused: a backup is never overwritten.
    let again = omnisim()
        .args(["backup"])
        .arg(&backup)
        .args(["--db", &app.db_url])
        .output()
        .unwrap();
    assert!(!again.status.success());
    // Restoring over a store a server holds is refused.
    let busy = omnisim()
        .args(["restore"])
        .arg(&backup)
        .args(["--db", &app.db_url])
        .output()
        .unwrap();
    assert!(!busy.status.success());
    assert!(
        String::from_utf8_lossy(&busy.stderr).contains("in use by another omnisim process"),
        "{}",
        String::from_utf8_lossy(&busy.stderr)
    );
    drop(app);

    // Restore into a store that has other content: it is replaced and the old one kept.
    let target = dir.path().join("restored.db");
    let target_url = format!("sqlite://{}", target.display());
    {
        let app = Application::build(ServeConfig::local(target_url.clone()))
            .await
            .unwrap();
        app.run_until(async {}).await.unwrap();
    }
    let out = omnisim()
        .args(["restore"])
        .arg(&backup)
        .args(["--db", &target_url])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("before-restore"), "{stdout}");
    let kept = std::fs::read_dir(dir.path())
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains("before-restore"))
        .count();
    assert!(kept >= 1, "the replaced store is kept");

    let restored = spawn_on(&target_url);
    let after = restored.get(&format!("/api/runs/{id}")).await;
    assert_eq!(after.status, 200);
    assert_eq!(after.text, before);
    let series_after = restored
        .get(&format!("/api/runs/{id}/series?format=csv"))
        .await
        .text;
    assert_eq!(series_after, series_before);

    // Something that is not a backup is refused and the store is left as it was.
    drop(restored);
    let junk = dir.path().join("junk.db");
    std::fs::write(&junk, b"hello").unwrap();
    let out = omnisim()
        .args(["restore"])
        .arg(&junk)
        .args(["--db", &target_url])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let restored = spawn_on(&target_url);
    assert_eq!(restored.get(&format!("/api/runs/{id}")).await.text, before);
}

/// A server on an existing store (the harness's `spawn_app` always makes a fresh one).
fn spawn_on(db_url: &str) -> TestApp {
    let url = db_url.to_string();
    spawn_app_with(move |c| c.db = url)
}

/// `GET /api/health` names the store the harness runs on (issue 18).
#[tokio::test]
async fn health_names_the_store() {
    let app = spawn_app();
    let health = app.get("/api/health").await.json();
    let want = if on_postgres() { "postgres" } else { "sqlite" };
    assert_eq!(health["store"], want, "{health}");
    assert_eq!(health["queue"]["queued"], 0);
}

/// `omnisim migrate` creates the schema of a new store and exits; a second time it has
/// nothing to do (issue 18 item 4).
#[tokio::test]
async fn migrate_creates_the_schema_and_exits() {
    let dir = tempfile::tempdir().unwrap();
    let pg_db = on_postgres()
        .then(|| common::pg::TempDatabase::create(&common::pg::cluster_url().unwrap()));
    let url = match &pg_db {
        Some(db) => db.url.clone(),
        None => format!("sqlite://{}", dir.path().join("m.db").display()),
    };
    for _ in 0..2 {
        let out = omnisim().args(["migrate", "--db", &url]).output().unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(String::from_utf8_lossy(&out.stdout).contains("migrated the"));
    }
    sqlx::any::install_default_drivers();
    let pool = sqlx::AnyPool::connect(&url).await.unwrap();
    let runs: i64 = sqlx::query_scalar("SELECT COUNT(*) FROM runs")
        .fetch_one(&pool)
        .await
        .unwrap();
    assert_eq!(runs, 0);
    pool.close().await;
}

/// Issue 30 item 4: a symlink or a hard link to the SQLite file let a second server start
/// on the same store (and recompute the first one's running run): the lock was on the
/// name `DB.lock`, not on the file.
#[cfg(unix)]
#[tokio::test]
async fn sqlite_only_a_second_server_through_a_symlink_or_a_hard_link_is_refused() {
    common::sqlite_only("the lock of a SQLite file; instances share PostgreSQL");
    let app = spawn_app();
    // The store's file (a run makes sure it holds data, not just the empty file).
    app.done_scenario_run("paperC-omni-square", 50.0).await;
    let db = omnisim::db::file_of(&app.db_url).unwrap().unwrap();
    let links = tempfile::tempdir().unwrap();
    let symlink = links.path().join("via-symlink.db");
    std::os::unix::fs::symlink(&db, &symlink).unwrap();
    let hard = links.path().join("via-hard-link.db");
    std::fs::hard_link(&db, &hard).unwrap();
    for (name, path) in [("symlink", &symlink), ("hard link", &hard)] {
        let url = format!("sqlite://{}", path.display());
        let second = Application::build(ServeConfig::local(url.clone())).await;
        let message = format!(
            "{:#}",
            second
                .err()
                .unwrap_or_else(|| panic!("a second server through a {name} is refused"))
        );
        assert!(
            message.contains("in use by another omnisim process"),
            "{name}: {message}"
        );
        if name == "symlink" {
            // The symlink finds the holder's own lock file: it is named.
            assert!(message.contains(&app.base), "{name}: {message}");
        } else {
            assert!(message.contains("hard link"), "{name}: {message}");
        }
        // The binary refuses too, and exits non-zero.
        let out = omnisim()
            .args(["serve", "--addr", "127.0.0.1:0", "--db", &url])
            .output()
            .unwrap();
        assert!(!out.status.success(), "{name}");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(
            stderr.contains("in use by another omnisim process"),
            "{name}: {stderr}"
        );
    }
    assert_eq!(app.get("/api/health").await.status, 200);
    // Once the first server stops, the store opens through either name.
    drop(app);
    let url = format!("sqlite://{}", hard.display());
    let again = Application::build(ServeConfig::local(url)).await;
    assert!(again.is_ok(), "{:#}", again.err().unwrap());
}

/// The columns of a CSV answer, parsed with Rust's correctly rounded `f64` parser.
fn csv_columns(text: &str) -> (Vec<String>, Vec<Vec<f64>>) {
    let mut lines = text.lines();
    let names: Vec<String> = lines
        .next()
        .expect("a header row")
        .split(',')
        .map(String::from)
        .collect();
    let mut columns = vec![Vec::new(); names.len()];
    for line in lines {
        for (column, cell) in columns.iter_mut().zip(line.split(',')) {
            column.push(cell.parse::<f64>().expect("a number"));
        }
    }
    (names, columns)
}

/// The stored bytes of a run's series.
async fn stored_series_bytes(app: &TestApp, id: &str) -> i64 {
    let pool = app.pool().await;
    let bytes: i64 = sqlx::query_scalar(
        "SELECT CAST(SUM(LENGTH(s.data)) AS BIGINT) FROM run_series s \
         JOIN runs r ON r.seq = s.run_seq WHERE r.id = $1",
    )
    .bind(id)
    .fetch_one(&pool)
    .await
    .unwrap();
    pool.close().await;
    bytes
}

/// Issue 31 item 3: a 10 s paper C square run's series (10 001 samples, 17 channels) is
/// stored in at most 20 kB (66 kB before): its time grid as a rate, its positions to
/// 0.1 µm, everything else exact. What the API serves is the computed series: every
/// column but the positions to the bit, the positions within 0.1 µm (and a run read back
/// from the store serves the same text as the one kept in memory after its computation).
#[tokio::test]
async fn a_stored_ten_second_run_takes_at_most_20_kb_and_serves_the_computed_values() {
    // A store of the test's own, which outlives the first server.
    let dir = tempfile::tempdir().unwrap();
    let own = format!("sqlite://{}", dir.path().join("s.db").display());
    let app = if on_postgres() {
        spawn_app()
    } else {
        spawn_on(&own)
    };
    let id = app.done_scenario_run("paperC-omni-square", 1000.0).await;
    let bytes = stored_series_bytes(&app, &id).await;
    assert!(bytes <= 20_000, "the series takes {bytes} bytes");
    let answer = app.get(&format!("/api/runs/{id}/series?format=csv")).await;
    assert_eq!(answer.status, 200);
    let (names, served) = csv_columns(&answer.text);
    let computed = omnisim::simulation::simulate(&scenario_request("paperC-omni-square", 1000.0))
        .unwrap()
        .series;
    assert_eq!(names, computed.column_names());
    assert_eq!(served[0].len(), 10_001);
    for ((name, served), exact) in names.iter().zip(&served).zip(computed.columns()) {
        if omnisim::db::codec::is_position(name) {
            let worst = served
                .iter()
                .zip(exact)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(worst <= 0.5e-7 * (1.0 + 1e-9), "{name}: off by {worst} m");
        } else {
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(served), bits(exact), "{name} is served exactly");
        }
    }
    if on_postgres() {
        return;
    }
    // Read back from the store by a new server: the same answer, byte for byte.
    drop(app);
    let again = spawn_on(&own);
    let reread = again
        .get(&format!("/api/runs/{id}/series?format=csv"))
        .await;
    assert_eq!(reread.status, 200);
    assert!(
        reread.text == answer.text,
        "the series read from the store differs from the one served after its computation"
    );
}

/// Issue 31 item 3: a store written by the build before `col-v2` still serves its runs:
/// a run whose channels are `f64le-xor-shuffle-lz4` blobs of the exact computed series (as
/// that build stored them) serves exactly those values, positions included.
#[tokio::test]
async fn sqlite_only_a_run_stored_with_the_old_codec_still_serves_its_exact_series() {
    common::sqlite_only("restarts a server on the same SQLite file");
    let dir = tempfile::tempdir().unwrap();
    let db = format!("sqlite://{}", dir.path().join("old.db").display());
    let app = spawn_on(&db);
    let id = app.done_scenario_run("paperC-omni-square", 100.0).await;
    drop(app);
    let computed = omnisim::simulation::simulate(&scenario_request("paperC-omni-square", 100.0))
        .unwrap()
        .series;
    {
        let pool = sqlx::SqlitePool::connect(&db).await.unwrap();
        let seq: i64 = sqlx::query_scalar("SELECT seq FROM runs WHERE id = ?")
            .bind(&id)
            .fetch_one(&pool)
            .await
            .unwrap();
        for (idx, values) in computed.columns().into_iter().enumerate() {
            let updated = sqlx::query(
                "UPDATE run_series SET codec = 'f64le-xor-shuffle-lz4', data = ? \
                 WHERE run_seq = ? AND idx = ?",
            )
            .bind(omnisim::db::codec::encode_column(values))
            .bind(seq)
            .bind(idx as i64)
            .execute(&pool)
            .await
            .unwrap()
            .rows_affected();
            assert_eq!(updated, 1);
        }
        pool.close().await;
    }
    let app = spawn_on(&db);
    let answer = app.get(&format!("/api/runs/{id}/series?format=csv")).await;
    assert_eq!(answer.status, 200, "{}", answer.text);
    let (names, served) = csv_columns(&answer.text);
    assert_eq!(names, computed.column_names());
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    for ((name, served), exact) in names.iter().zip(&served).zip(computed.columns()) {
        assert_eq!(bits(served), bits(exact), "{name}");
    }
    // The JSON answer and a figure read it too.
    assert_eq!(app.get(&format!("/api/runs/{id}/series")).await.status, 200);
}

/// Issue 31 item 3: the WAL no longer grows without bound while readers hold snapshots.
/// A reader holds a read transaction open while 80 MB are written, so no checkpoint can
/// start the WAL over (it grows past `journal_size_limit`); once the reader is gone the
/// server's checkpoint loop copies it and cuts it back under the limit, with no further
/// write to do it (a PASSIVE checkpoint alone left it at its full size).
#[tokio::test]
async fn sqlite_only_the_wal_goes_back_under_its_limit_once_a_long_reader_is_gone() {
    common::sqlite_only("the WAL of a SQLite file");
    let app = spawn_app();
    let wal = {
        let mut name = omnisim::db::file_of(&app.db_url)
            .unwrap()
            .unwrap()
            .into_os_string();
        name.push("-wal");
        std::path::PathBuf::from(name)
    };
    let options = <sqlx::sqlite::SqliteConnectOptions as std::str::FromStr>::from_str(&app.db_url)
        .unwrap()
        .busy_timeout(Duration::from_secs(30));
    let pool = sqlx::sqlite::SqlitePoolOptions::new()
        .max_connections(2)
        .connect_with(options)
        .await
        .unwrap();
    sqlx::query("CREATE TABLE filler (x BLOB)")
        .execute(&pool)
        .await
        .unwrap();
    let mut reader = pool.begin().await.unwrap();
    let _: i64 = sqlx::query_scalar("SELECT COUNT(*) FROM runs")
        .fetch_one(&mut *reader)
        .await
        .unwrap();
    for _ in 0..80 {
        sqlx::query("INSERT INTO filler SELECT randomblob(100000) FROM (SELECT 1 UNION ALL SELECT 2 UNION ALL SELECT 3 UNION ALL SELECT 4 UNION ALL SELECT 5 UNION ALL SELECT 6 UNION ALL SELECT 7 UNION ALL SELECT 8 UNION ALL SELECT 9 UNION ALL SELECT 10)")
            .execute(&pool)
            .await
            .unwrap();
    }
    let len = || std::fs::metadata(&wal).map_or(0, |m| m.len());
    assert!(
        len() > omnisim::db::JOURNAL_SIZE_LIMIT,
        "the held snapshot kept the WAL from starting over: {} bytes",
        len()
    );
    reader.rollback().await.unwrap();
    pool.close().await;
    // The loop runs four times a second (and waits 2 s after a try the reader defeated).
    let start = std::time::Instant::now();
    while len() > omnisim::db::JOURNAL_SIZE_LIMIT {
        assert!(
            start.elapsed() < Duration::from_secs(30),
            "the WAL is still {} bytes",
            len()
        );
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    // Nothing was lost on the way.
    let pool = app.pool().await;
    let rows: i64 = sqlx::query_scalar("SELECT COUNT(*) FROM filler")
        .fetch_one(&pool)
        .await
        .unwrap();
    assert_eq!(rows, 800);
    pool.close().await;
    assert_eq!(app.get("/api/health").await.status, 200);
}

/// The health's `integrity` field: `ok` once the background check of a sound SQLite store
/// is done, `not_checked` on PostgreSQL.
#[tokio::test]
async fn health_reports_the_integrity_check() {
    let app = spawn_app();
    let want = if on_postgres() { "not_checked" } else { "ok" };
    let start = std::time::Instant::now();
    loop {
        let health = app.get("/api/health").await;
        assert_eq!(health.status, 200, "{}", health.text);
        let integrity = health.json()["integrity"].as_str().unwrap().to_string();
        if integrity == want {
            break;
        }
        assert_eq!(integrity, "checking", "{}", health.text);
        assert!(start.elapsed() < Duration::from_secs(30));
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
}

/// Issue 31 item 4: the start no longer reads the whole store. Damage deep inside a
/// table (a page the start does not read) no longer keeps the server from starting: the
/// background `quick_check` finds it, `GET /api/health` answers 503 with `integrity:
/// "damaged: ..."`, and `omnisim check` says the same and how to recover, exiting 1.
#[tokio::test]
async fn damage_deep_in_a_table_is_reported_by_health_and_omnisim_check() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("deep.db");
    let db = format!("sqlite://{}", path.display());
    {
        let app = Application::build(ServeConfig::local(db.clone()))
            .await
            .unwrap();
        app.run_until(async {}).await.unwrap();
    }
    let ok = omnisim().args(["check", "--db", &db]).output().unwrap();
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
    assert!(String::from_utf8_lossy(&ok.stdout).starts_with("ok"));
    let pool = sqlx::SqlitePool::connect(&db).await.unwrap();
    sqlx::query("CREATE TABLE filler (x BLOB)")
        .execute(&pool)
        .await
        .unwrap();
    for _ in 0..50 {
        sqlx::query("INSERT INTO filler VALUES (randomblob(3000))")
            .execute(&pool)
            .await
            .unwrap();
    }
    sqlx::query("PRAGMA wal_checkpoint(TRUNCATE)")
        .execute(&pool)
        .await
        .unwrap();
    let page_size: i64 = sqlx::query_scalar("PRAGMA page_size")
        .fetch_one(&pool)
        .await
        .unwrap();
    // The last leaf of the table (its last row's page): not on the way to its first row.
    let last_page: i64 = sqlx::query_scalar("PRAGMA page_count")
        .fetch_one(&pool)
        .await
        .unwrap();
    let root: i64 = sqlx::query_scalar("SELECT rootpage FROM sqlite_master WHERE name = 'filler'")
        .fetch_one(&pool)
        .await
        .unwrap();
    assert!(last_page > root + 1);
    pool.close().await;
    let mut bytes = std::fs::read(&path).unwrap();
    let start = ((last_page - 1) * page_size) as usize;
    for (i, b) in bytes[start..start + page_size as usize]
        .iter_mut()
        .enumerate()
    {
        *b = (i * 37 % 251) as u8;
    }
    std::fs::write(&path, &bytes).unwrap();

    let out = omnisim().args(["check", "--db", &db]).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("damaged"), "{stderr}");
    assert!(stderr.contains("omnisim restore"), "{stderr}");

    let app = spawn_on(&db);
    let start = std::time::Instant::now();
    let health = loop {
        let health = app.get("/api/health").await;
        let integrity = health.json()["integrity"].as_str().unwrap().to_string();
        if integrity != "checking" {
            break health;
        }
        assert!(start.elapsed() < Duration::from_secs(30));
        tokio::time::sleep(Duration::from_millis(20)).await;
    };
    assert_eq!(health.status, 503, "{}", health.text);
    let body = health.json();
    assert_eq!(body["status"], "degraded");
    assert!(
        body["integrity"].as_str().unwrap().starts_with("damaged: "),
        "{body}"
    );
}
