//! TODO(nozzle_path): being written.
