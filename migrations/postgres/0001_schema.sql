-- The PostgreSQL store (issue 18): the schema of the SQLite migrations in ../ (0001 to
-- 0050), in one file, with PostgreSQL's types: INTEGER there is BIGINT here (sqlx reads
-- both as i64), REAL is DOUBLE PRECISION, BLOB is BYTEA, a flag is BOOLEAN. Times stay
-- RFC 3339 text (UTC, milliseconds: they sort as text) so that both stores answer alike.
-- Never edit this file once applied: add a new migration, here and in ../.

CREATE TABLE comparisons (
    id          TEXT PRIMARY KEY NOT NULL,
    created_at  TEXT NOT NULL,
    label       TEXT,
    request     TEXT NOT NULL
);

CREATE TABLE sweeps (
    id            TEXT PRIMARY KEY NOT NULL,
    created_at    TEXT NOT NULL,
    label         TEXT,
    request       TEXT NOT NULL,
    paths         TEXT NOT NULL,
    runs          BIGINT NOT NULL,
    store_series  BOOLEAN NOT NULL,
    cancelled_at  TEXT
);

-- The runs and the job queue several instances share: a worker claims the first queued
-- row by (priority, seq) with FOR UPDATE SKIP LOCKED and holds a lease on it
-- (leased_until, renewed while it runs); a run whose lease ran out (its instance died) is
-- queued again, up to a limit of attempts.
CREATE TABLE runs (
    seq            BIGSERIAL PRIMARY KEY,
    id             TEXT NOT NULL UNIQUE,
    status         TEXT NOT NULL DEFAULT 'queued'
                   CHECK (status IN ('queued', 'running', 'done', 'failed', 'cancelled')),
    label          TEXT,
    scenario       TEXT,
    comparison_id  TEXT REFERENCES comparisons (id) ON DELETE CASCADE,
    request        TEXT NOT NULL,
    progress       DOUBLE PRECISION NOT NULL DEFAULT 0,
    attempts       BIGINT NOT NULL DEFAULT 0,
    created_at     TEXT NOT NULL,
    started_at     TEXT,
    finished_at    TEXT,
    compute_ms     DOUBLE PRECISION,
    error          TEXT,
    summary        TEXT,
    result_meta    TEXT,
    priority       BIGINT NOT NULL DEFAULT 0,
    sweep_id       TEXT REFERENCES sweeps (id) ON DELETE CASCADE,
    sweep_values   TEXT,
    store_series   BOOLEAN NOT NULL DEFAULT TRUE,
    leased_until   TIMESTAMPTZ,                     -- the claim's lease, the store's clock
    leased_by      TEXT                             -- the instance holding it
);
CREATE INDEX runs_by_status ON runs (status, seq);
CREATE INDEX runs_by_label ON runs (label, seq);
CREATE INDEX runs_by_comparison ON runs (comparison_id, seq);
CREATE INDEX runs_queue ON runs (status, priority, seq);
CREATE INDEX runs_leases ON runs (leased_until) WHERE status = 'running';
CREATE INDEX runs_by_sweep ON runs (sweep_id, status);

CREATE TABLE run_series (
    run_seq   BIGINT NOT NULL REFERENCES runs (seq) ON DELETE CASCADE,
    idx       BIGINT NOT NULL,
    name      TEXT NOT NULL,
    codec     TEXT NOT NULL,
    samples   BIGINT NOT NULL,
    data      BYTEA NOT NULL,
    PRIMARY KEY (run_seq, idx)
);

CREATE TABLE comparison_rows (
    comparison_id  TEXT NOT NULL REFERENCES comparisons (id) ON DELETE CASCADE,
    position       BIGINT NOT NULL,
    run_id         TEXT NOT NULL,
    robot          TEXT NOT NULL,
    architecture   TEXT NOT NULL,
    mode           TEXT NOT NULL,
    PRIMARY KEY (comparison_id, position)
);

CREATE TABLE mode_plans (
    id          TEXT PRIMARY KEY NOT NULL,
    created_at  TEXT NOT NULL,
    request     TEXT NOT NULL,
    plan        TEXT NOT NULL
);

CREATE TABLE voltage_sweeps (
    id          TEXT PRIMARY KEY NOT NULL,
    created_at  TEXT NOT NULL,
    request     TEXT NOT NULL,
    result      TEXT NOT NULL
);

CREATE TABLE experiments (
    seq           BIGSERIAL PRIMARY KEY,
    id            TEXT NOT NULL UNIQUE,
    name          TEXT NOT NULL,
    created_at    TEXT NOT NULL,
    filename      TEXT,
    content_type  TEXT NOT NULL,
    size_bytes    BIGINT NOT NULL,
    samples       BIGINT NOT NULL,
    duration_s    DOUBLE PRECISION NOT NULL,
    meta          TEXT NOT NULL,
    parse         TEXT NOT NULL
);

CREATE TABLE experiment_files (
    experiment_seq  BIGINT NOT NULL REFERENCES experiments (seq) ON DELETE CASCADE,
    idx             BIGINT NOT NULL,
    data            BYTEA NOT NULL,
    PRIMARY KEY (experiment_seq, idx)
);

CREATE TABLE experiment_series (
    experiment_seq  BIGINT NOT NULL REFERENCES experiments (seq) ON DELETE CASCADE,
    idx             BIGINT NOT NULL,
    name            TEXT NOT NULL,
    codec           TEXT NOT NULL,
    samples         BIGINT NOT NULL,
    data            BYTEA NOT NULL,
    PRIMARY KEY (experiment_seq, idx)
);

CREATE TABLE validations (
    seq             BIGSERIAL PRIMARY KEY,
    id              TEXT NOT NULL UNIQUE,
    created_at      TEXT NOT NULL,
    run_id          TEXT NOT NULL,
    experiment_seq  BIGINT NOT NULL REFERENCES experiments (seq),
    architecture    TEXT NOT NULL,
    result          TEXT NOT NULL
);
CREATE INDEX validations_by_experiment ON validations (experiment_seq);

CREATE TABLE calibrations (
    id           TEXT PRIMARY KEY,
    created_at   TEXT NOT NULL,
    started_at   TEXT,
    finished_at  TEXT,
    status       TEXT NOT NULL,
    label        TEXT,
    request      TEXT NOT NULL,
    progress     TEXT,
    result       TEXT,
    error        TEXT
);

-- Waking and following across instances (LISTEN/NOTIFY): `omnisim_queue` says a run is
-- queued (workers wake; their poll is the safety net); `omnisim_runs` says a run's status
-- or progress changed ("STATUS ID PROGRESS", so that SSE on any instance follows it and
-- a cancel stops the instance computing it) or that it was deleted ("deleted ID", so that
-- every instance forgets what it keeps in memory of it); `omnisim_experiments` says a log
-- was deleted. Identical notifications of one transaction are delivered once.
CREATE FUNCTION omnisim_runs_notify() RETURNS trigger LANGUAGE plpgsql AS $$
BEGIN
    IF TG_OP = 'DELETE' THEN
        PERFORM pg_notify('omnisim_runs', 'deleted ' || OLD.id);
        RETURN OLD;
    END IF;
    IF NEW.status = 'queued' THEN
        PERFORM pg_notify('omnisim_queue', '');
    END IF;
    IF TG_OP = 'UPDATE' THEN
        PERFORM pg_notify('omnisim_runs', NEW.status || ' ' || NEW.id || ' ' || NEW.progress);
    END IF;
    RETURN NEW;
END
$$;
CREATE TRIGGER runs_notify AFTER INSERT OR DELETE OR UPDATE OF status, progress ON runs
    FOR EACH ROW EXECUTE FUNCTION omnisim_runs_notify();

CREATE FUNCTION omnisim_experiments_notify() RETURNS trigger LANGUAGE plpgsql AS $$
BEGIN
    PERFORM pg_notify('omnisim_experiments', 'deleted ' || OLD.id);
    RETURN OLD;
END
$$;
CREATE TRIGGER experiments_notify AFTER DELETE ON experiments
    FOR EACH ROW EXECUTE FUNCTION omnisim_experiments_notify();
