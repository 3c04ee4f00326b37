//! TEMPORARY contract placeholder (replaced by the kinematics branch).
/// Base pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BasePose {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// theta.
    pub theta: f64,
}
/// Joints.
pub type Joints = nalgebra::Vector6<f64>;
