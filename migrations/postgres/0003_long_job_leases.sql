-- Leases for long jobs and calibrations (issue 16 item 5, issue 18 item 2), as runs have:
-- several instances share this store, so the instance computing a mode plan, a voltage
-- sweep or a calibration holds a lease on its row (`leased_by`, `leased_until` on the
-- store's clock) and renews it while it works. A row whose lease ran out (its instance
-- died) is taken back by another instance: queued again, or failed after `attempts`
-- claims. A cancel from any instance ends the row; the holder sees it at its next renewal
-- and stops. SQLite stores have one server per file and no leases (nothing to add there).
ALTER TABLE long_jobs ADD COLUMN leased_by TEXT;
ALTER TABLE long_jobs ADD COLUMN leased_until TIMESTAMPTZ;
CREATE INDEX long_jobs_leases ON long_jobs (leased_until) WHERE status = 'running';

ALTER TABLE calibrations ADD COLUMN attempts BIGINT NOT NULL DEFAULT 0;
ALTER TABLE calibrations ADD COLUMN leased_by TEXT;
ALTER TABLE calibrations ADD COLUMN leased_until TIMESTAMPTZ;
CREATE INDEX calibrations_leases ON calibrations (leased_until)
    WHERE status IN ('queued', 'running');
