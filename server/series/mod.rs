//! The series layer, below the routes and beside the store: what runs, logs and
//! validations are served as. The stored codec lives in `db::codec`; here are the
//! one answer of a series route ([`answer`]: runs, logs and validations alike), the
//! decoded series kept in memory ([`decoded`]), the cache of rendered answers
//! ([`answers`]) with their byte budget ([`lru`]), time windows ([`window`]), downsampling
//! ([`downsample`]), the derived energy column ([`energy`]), the CSV encoding ([`csv`]) the answers built from them ([`encode`]) and a validation's two sides
//! aligned again ([`aligned`]). Both caches are owned by `AppState`
//! (no process-wide state), as is the cache of rendered figures ([`figures`]), and routes, workers and figures use them alike.

pub mod aligned;
pub mod answer;
pub mod answers;
pub mod csv;
pub mod decoded;
pub mod downsample;
pub mod encode;
pub mod energy;
pub mod figures;
pub mod logs;
pub mod lru;
pub mod stored;
pub mod window;
