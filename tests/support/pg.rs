//! A throwaway PostgreSQL database per test server (issue 18). `scripts/test.sh` starts a
//! cluster (scripts/pg-test-cluster.sh) and exports its URL as `OMNISIM_TEST_PG`; with
//! `OMNISIM_TEST_STORE=postgres` the API test harness gives every server a database of
//! its own on it, dropped when the server is. Shared by the harness, the two-instance
//! tests and the benchmarks (`#[path]` modules).
#![allow(dead_code)]

use sqlx::{Connection, Executor};

/// The URL of the test cluster (its `postgres` database), if there is one.
pub fn cluster_url() -> Option<String> {
    std::env::var("OMNISIM_TEST_PG")
        .ok()
        .filter(|u| !u.trim().is_empty())
}

/// Whether the API test harness runs its servers on PostgreSQL.
pub fn harness_on_postgres() -> bool {
    std::env::var("OMNISIM_TEST_STORE").is_ok_and(|s| s == "postgres")
}

/// `url` with its database name replaced by `name`.
pub fn with_database(url: &str, name: &str) -> String {
    let (base, query) = match url.split_once('?') {
        Some((b, q)) => (b, Some(q)),
        None => (url, None),
    };
    let scheme_end = base.find("://").map_or(0, |i| i + 3);
    let path_start = base[scheme_end..]
        .find('/')
        .map_or(base.len(), |i| scheme_end + i);
    let mut out = format!("{}/{name}", &base[..path_start]);
    if let Some(q) = query {
        out.push('?');
        out.push_str(q);
    }
    out
}

/// Runs an async block on a runtime of its own thread (callable from inside a runtime).
fn block_on<T: Send + 'static>(f: impl std::future::Future<Output = T> + Send + 'static) -> T {
    std::thread::spawn(move || {
        tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .expect("a runtime")
            .block_on(f)
    })
    .join()
    .expect("the helper thread does not panic")
}

/// A database created on the test cluster, dropped (with its connections) on drop.
pub struct TempDatabase {
    admin: String,
    name: String,
    pub url: String,
}

impl TempDatabase {
    /// A fresh, empty database on the cluster at `admin` (a URL whose database exists).
    pub fn create(admin: &str) -> TempDatabase {
        let name = format!("omnisim_test_{}", uuid::Uuid::now_v7().simple());
        let (a, n) = (admin.to_string(), name.clone());
        block_on(async move {
            let mut conn = sqlx::PgConnection::connect(&a)
                .await
                .unwrap_or_else(|e| panic!("connecting to the test cluster {a}: {e}"));
            conn.execute(sqlx::AssertSqlSafe(format!("CREATE DATABASE {n}")))
                .await
                .expect("CREATE DATABASE");
            let _ = conn.close().await;
        });
        TempDatabase {
            url: with_database(admin, &name),
            admin: admin.to_string(),
            name,
        }
    }
}

impl Drop for TempDatabase {
    fn drop(&mut self) {
        let (a, n) = (self.admin.clone(), self.name.clone());
        block_on(async move {
            if let Ok(mut conn) = sqlx::PgConnection::connect(&a).await {
                let _ = conn
                    .execute(sqlx::AssertSqlSafe(format!(
                        "DROP DATABASE IF EXISTS {n} WITH (FORCE)"
                    )))
                    .await;
                let _ = conn.close().await;
            }
        });
    }
}
