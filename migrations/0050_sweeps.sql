-- Parameter sweeps (issue 18 item 3, issue 16 item 2): a base run request and a grid or
-- random sample of values at paths into it, expanded into ordinary queued runs. Sweep
-- runs carry a higher `priority` number than interactive runs (0): workers claim by
-- (priority, seq), so a run submitted by hand never waits behind a sweep.
CREATE TABLE sweeps (
    id            TEXT PRIMARY KEY NOT NULL,        -- UUID v7 (sorts by creation)
    created_at    TEXT NOT NULL,                    -- RFC 3339, UTC
    label         TEXT,
    request       TEXT NOT NULL,                    -- the request as received (JSON)
    paths         TEXT NOT NULL,                    -- JSON array: the varied paths, in order
    runs          INTEGER NOT NULL,                 -- how many runs it expanded into
    store_series  INTEGER NOT NULL,                 -- 0: summaries only
    cancelled_at  TEXT                              -- set by POST /api/sweeps/{id}/cancel
);

ALTER TABLE runs ADD COLUMN priority INTEGER NOT NULL DEFAULT 0;
ALTER TABLE runs ADD COLUMN sweep_id TEXT REFERENCES sweeps (id) ON DELETE CASCADE;
-- JSON array of the run's values, in the order of its sweep's `paths`.
ALTER TABLE runs ADD COLUMN sweep_values TEXT;
-- 0: the worker stores the summary only; the series is recomputed on demand.
ALTER TABLE runs ADD COLUMN store_series INTEGER NOT NULL DEFAULT 1;

CREATE INDEX runs_queue ON runs (status, priority, seq);
-- Covering for a sweep's counts by status (polled while it runs): no table lookups.
CREATE INDEX runs_by_sweep ON runs (sweep_id, status);
