-- The service's store (issue 3). The runs table is also the job queue: a worker claims
-- the oldest `queued` row by setting it `running`; a start after a crash puts `running`
-- rows back to `queued`. Never edit this file once applied: add a new migration.

CREATE TABLE comparisons (
    id          TEXT PRIMARY KEY NOT NULL,          -- UUID v7
    created_at  TEXT NOT NULL,                      -- RFC 3339, UTC
    label       TEXT,
    request     TEXT NOT NULL                       -- the request as received (JSON)
);

CREATE TABLE runs (
    seq            INTEGER PRIMARY KEY AUTOINCREMENT, -- queue order and list cursor
    id             TEXT NOT NULL UNIQUE,              -- UUID v7, the public id
    status         TEXT NOT NULL DEFAULT 'queued'
                   CHECK (status IN ('queued', 'running', 'done', 'failed', 'cancelled')),
    label          TEXT,
    scenario       TEXT,
    comparison_id  TEXT REFERENCES comparisons (id) ON DELETE CASCADE,
    request        TEXT NOT NULL,                     -- the resolved SimRequest (JSON)
    progress       REAL NOT NULL DEFAULT 0,
    attempts       INTEGER NOT NULL DEFAULT 0,        -- claims, > 1 after a restart
    created_at     TEXT NOT NULL,
    started_at     TEXT,
    finished_at    TEXT,
    compute_ms     REAL,                              -- simulation time of the last attempt
    error          TEXT,                              -- {"code", "message", "details"} (JSON)
    summary        TEXT,                              -- API.md SUMMARY (JSON, as first written)
    result_meta    TEXT                               -- model, friction, supply_v, sample_hz, warnings
);
CREATE INDEX runs_by_status ON runs (status, seq);
CREATE INDEX runs_by_label ON runs (label, seq);
CREATE INDEX runs_by_comparison ON runs (comparison_id, seq);

-- One row per channel of a run's series: a typed little-endian BLOB (see server/db/series.rs
-- for the codecs), never a row per sample.
CREATE TABLE run_series (
    run_seq   INTEGER NOT NULL REFERENCES runs (seq) ON DELETE CASCADE,
    idx       INTEGER NOT NULL,                       -- column position, API.md order
    name      TEXT NOT NULL,                          -- t_s, x_m, ..., p_w
    codec     TEXT NOT NULL,                          -- e.g. f64le-xor-shuffle-lz4
    samples   INTEGER NOT NULL,
    data      BLOB NOT NULL,
    PRIMARY KEY (run_seq, idx)
);

-- Which (robot, mode) each run of a comparison stands for, in table order.
CREATE TABLE comparison_rows (
    comparison_id  TEXT NOT NULL REFERENCES comparisons (id) ON DELETE CASCADE,
    position       INTEGER NOT NULL,
    run_id         TEXT NOT NULL,
    robot          TEXT NOT NULL,
    architecture   TEXT NOT NULL,
    mode           TEXT NOT NULL,
    PRIMARY KEY (comparison_id, position)
);
