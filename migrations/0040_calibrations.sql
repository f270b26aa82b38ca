-- Calibrations (issue 14, MODEL.md 10): a fit of robot parameters to measured logs or
-- published means. The request is kept as sent; the result is the answer of
-- GET /api/calibrations/{id} without its envelope. Experiments are named in the request,
-- not referenced: deleting a log leaves its calibrations readable.

CREATE TABLE calibrations (
    id           TEXT PRIMARY KEY,                 -- UUID v7 (sorts by creation)
    created_at   TEXT NOT NULL,                    -- RFC 3339, UTC
    started_at   TEXT,
    finished_at  TEXT,
    status       TEXT NOT NULL,                    -- queued | running | done | failed | cancelled
    label        TEXT,
    request      TEXT NOT NULL,                    -- JSON
    progress     TEXT,                             -- JSON {iteration, cost, evaluations}
    result       TEXT,                             -- JSON, when done
    error        TEXT                              -- JSON error object, when failed
);
