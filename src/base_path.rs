//! TODO(base_path): being written.
