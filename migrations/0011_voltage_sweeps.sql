-- Voltage sweeps (issue 5): one or more motions run with the dynamic model at several
-- supply voltages, computed on the simulation threads and stored whole.
CREATE TABLE voltage_sweeps (
    id          TEXT PRIMARY KEY NOT NULL,          -- UUID v7
    created_at  TEXT NOT NULL,                      -- RFC 3339, UTC
    request     TEXT NOT NULL,                      -- the request as received (JSON)
    result      TEXT NOT NULL                       -- the sweep (JSON)
);
