//! TODO(checks): being written.
