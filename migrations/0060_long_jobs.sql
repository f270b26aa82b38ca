-- Long jobs (issue 16 item 2): mode plans and voltage sweeps are queued like runs and
-- run one at a time on the long-work thread, never on the runs' simulation threads. A
-- done job's answer is stored in `mode_plans` / `voltage_sweeps` under the same id, so
-- `GET /api/mode-plans/{id}` of a done plan answers exactly as before.
CREATE TABLE long_jobs (
    seq          INTEGER PRIMARY KEY AUTOINCREMENT, -- claim order
    id           TEXT NOT NULL UNIQUE,              -- UUID v7, the plan's or sweep's id
    kind         TEXT NOT NULL,                     -- mode_plan | voltage_sweep
    status       TEXT NOT NULL,                     -- queued | running | done | failed | cancelled
    progress     REAL NOT NULL DEFAULT 0,           -- 0..1
    attempts     INTEGER NOT NULL DEFAULT 0,        -- starts (a restart re-runs a running job)
    created_at   TEXT NOT NULL,                     -- RFC 3339, UTC
    started_at   TEXT,
    finished_at  TEXT,
    request      TEXT NOT NULL,                     -- the resolved job input (JSON)
    error        TEXT                               -- {status, code, message, details} when failed
);
CREATE INDEX long_jobs_by_status ON long_jobs (status, seq);
