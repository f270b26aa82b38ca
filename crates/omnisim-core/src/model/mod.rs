//! The physics of MODEL.md: robots and wheels (1), kinematics (2), friction (3), the
//! quasi-static model (4), the dynamic model (5), trajectories (6) and paper A's sizing chain. Nothing here knows
//! about the web server or the database: the service calls this module, never the reverse.

pub mod dynamic;
pub mod error;
pub mod friction;
pub mod kinematics;
pub mod limits;
pub mod quasistatic;
pub mod robot;
pub mod series;
pub mod sizing;
pub mod trajectory;
pub mod watch;
pub mod wheel;

pub use error::{FieldError, ModelError};
pub use friction::FrictionModel;
pub use robot::{Architecture, Robot, RobotDoc};
pub use series::Series;
pub use trajectory::{DrivingMode, Trajectory, TrajectoryDoc};
