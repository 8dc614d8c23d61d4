//! The simulation driver shared by `ringpack simulate` and the ROS node.

pub mod accuracy;
pub mod figures;
pub mod model;
pub mod offline;
pub mod params;
pub mod periodic;
pub mod simulation;
pub mod summary;
