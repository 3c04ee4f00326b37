//! TODO(kinematics): being written.
