//! TODO(robot): being written.
