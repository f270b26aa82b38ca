//! Group commit for `POST /api/runs`: concurrent submissions are written together, in one
//! multi-row INSERT, by one task. Under load this turns fifty round trips to the single
//! writer connection into one; a 202 is still only sent once the run is committed.

use tokio::sync::{mpsc, oneshot};

use crate::db::runs::{self, NewRun};

/// Most runs written by one statement.
const BATCH: usize = 256;

type Reply = oneshot::Sender<Result<(), String>>;

#[derive(Clone)]
pub struct Intake {
    tx: mpsc::Sender<(NewRun, Reply)>,
}

impl Intake {
    pub fn start(pool: crate::db::Pool) -> Intake {
        let (tx, mut rx) = mpsc::channel::<(NewRun, Reply)>(4 * BATCH);
        tokio::spawn(async move {
            while let Some(first) = rx.recv().await {
                let mut batch = vec![first];
                while batch.len() < BATCH {
                    match rx.try_recv() {
                        Ok(item) => batch.push(item),
                        Err(_) => break,
                    }
                }
                let (new_runs, replies): (Vec<NewRun>, Vec<Reply>) = batch.into_iter().unzip();
                let result = runs::insert_many(&pool, &new_runs)
                    .await
                    .map_err(|e| e.to_string());
                for reply in replies {
                    let _ = reply.send(result.clone());
                }
            }
        });
        Intake { tx }
    }

    /// Stores a run; returns once it is committed.
    pub async fn submit(&self, run: NewRun) -> anyhow::Result<()> {
        let (reply, answer) = oneshot::channel();
        self.tx
            .send((run, reply))
            .await
            .map_err(|_| anyhow::anyhow!("the intake task has stopped"))?;
        answer
            .await
            .map_err(|_| anyhow::anyhow!("the intake task has stopped"))?
            .map_err(|e| anyhow::anyhow!("storing a run: {e}"))
    }
}
