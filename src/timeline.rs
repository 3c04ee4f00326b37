//! TODO(timeline): being written.
