//! TODO(trajectory): being written.
