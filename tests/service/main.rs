//! The tests against the real server: the HTTP API (`api_*`, each on a server of its own
//! with a fresh store: SQLite, or PostgreSQL with `OMNISIM_TEST_STORE=postgres`), the
//! command line, several instances on one PostgreSQL store (`instances`, ignored without
//! `OMNISIM_TEST_PG`). One test binary (issue 28 item 7); `cargo nextest run --test service`.

#[path = "../support/binary.rs"]
mod binary;
#[path = "../support/cdr.rs"]
mod cdr;
#[path = "../common/mod.rs"]
mod common;
#[path = "../support/mod.rs"]
mod support;

mod api_bounds;
mod api_calibrations;
mod api_checksums;
mod api_comparisons;
mod api_concurrency;
mod api_contract;
mod api_decisions;
mod api_dynamic;
mod api_errors;
mod api_experiments;
mod api_figures;
mod api_light;
mod api_limits;
mod api_logs;
mod api_long_jobs;
mod api_motor_counts;
mod api_openapi;
mod api_openapi_strict;
mod api_plans;
mod api_preview;
mod api_restart;
mod api_run_fuzz;
mod api_runs;
mod api_schema_conformance;
mod api_security;
mod api_series_cache;
mod api_store;
mod api_sweeps;
mod api_validation_series;
mod cli;
mod dynamic;
mod energy_optimal;
mod instances;
mod logformats;
mod logformats_db3;
mod urdf;
