//! TODO(simulate): being written.
