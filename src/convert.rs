//! TODO(convert): being written.
