//! The default method's own parts, beside the paper's algorithm in [`segment`](crate::segment):
//! the body-centric feature frames ([`body`]) it compares instead of world velocities, and
//! the prominent-peak rule ([`peaks`]) it picks boundaries with instead of every maximum
//! above theta. The segmenter itself is the paper's, unchanged.

pub mod body;
pub mod contacts;
pub mod cycles;
pub mod gait;
pub mod locomotion;
pub mod loops;
pub mod peaks;
pub mod signal;
