-- Long jobs (issue 16 item 2; ../0060_long_jobs.sql): mode plans and voltage sweeps queued
-- and run one at a time by each instance's long-work runner (claimed with FOR UPDATE
-- SKIP LOCKED). A done job's answer is in mode_plans / voltage_sweeps under the same id.
CREATE TABLE long_jobs (
    seq          BIGSERIAL PRIMARY KEY,
    id           TEXT NOT NULL UNIQUE,
    kind         TEXT NOT NULL,
    status       TEXT NOT NULL,
    progress     DOUBLE PRECISION NOT NULL DEFAULT 0,
    attempts     BIGINT NOT NULL DEFAULT 0,
    created_at   TEXT NOT NULL,
    started_at   TEXT,
    finished_at  TEXT,
    request      TEXT NOT NULL,
    error        TEXT
);
CREATE INDEX long_jobs_by_status ON long_jobs (status, seq);
