-- Mode plans (issue 6): a plan is computed on the simulation threads when it is posted
-- and stored whole, so `GET /api/mode-plans/{id}` returns exactly what the POST returned.
CREATE TABLE mode_plans (
    id          TEXT PRIMARY KEY NOT NULL,          -- UUID v7
    created_at  TEXT NOT NULL,                      -- RFC 3339, UTC
    request     TEXT NOT NULL,                      -- the request as received (JSON)
    plan        TEXT NOT NULL                       -- the plan (JSON)
);
