-- Measured current logs and their validations against runs (issue 4). An experiment is
-- stored with its original bytes (in 1 MiB chunks, so neither side of the database
-- driver holds a second copy of a large file at once) and its parsed series (one BLOB
-- per channel, the codec of run_series), all written in one transaction.

CREATE TABLE experiments (
    seq           INTEGER PRIMARY KEY AUTOINCREMENT,
    id            TEXT NOT NULL UNIQUE,               -- UUID v7, the public id
    name          TEXT NOT NULL,
    created_at    TEXT NOT NULL,                      -- RFC 3339, UTC
    filename      TEXT,                               -- as uploaded, if given
    content_type  TEXT NOT NULL,                      -- of the original file
    size_bytes    INTEGER NOT NULL,
    samples       INTEGER NOT NULL,
    duration_s    REAL NOT NULL,
    meta          TEXT NOT NULL,                      -- the upload's options (JSON)
    parse         TEXT NOT NULL                       -- columns, units, delimiter, warnings (JSON)
);

CREATE TABLE experiment_files (
    experiment_seq  INTEGER NOT NULL REFERENCES experiments (seq) ON DELETE CASCADE,
    idx             INTEGER NOT NULL,                 -- chunk position
    data            BLOB NOT NULL,
    PRIMARY KEY (experiment_seq, idx)
);

CREATE TABLE experiment_series (
    experiment_seq  INTEGER NOT NULL REFERENCES experiments (seq) ON DELETE CASCADE,
    idx             INTEGER NOT NULL,                 -- column position
    name            TEXT NOT NULL,                    -- t_s, M1_a..Mn_a, total_a, voltage_v
    codec           TEXT NOT NULL,
    samples         INTEGER NOT NULL,
    data            BLOB NOT NULL,
    PRIMARY KEY (experiment_seq, idx)
);

-- A validation keeps the architecture of its run, so the report of paper C Table 7 still
-- reads after the run is deleted. Deleting an experiment that validations use fails
-- (no ON DELETE action) unless the validations go first (`?cascade=true`).
CREATE TABLE validations (
    seq             INTEGER PRIMARY KEY AUTOINCREMENT,
    id              TEXT NOT NULL UNIQUE,             -- UUID v7
    created_at      TEXT NOT NULL,
    run_id          TEXT NOT NULL,
    experiment_seq  INTEGER NOT NULL REFERENCES experiments (seq),
    architecture    TEXT NOT NULL,
    result          TEXT NOT NULL                     -- the answer of POST /api/validations (JSON)
);
CREATE INDEX validations_by_experiment ON validations (experiment_seq);
