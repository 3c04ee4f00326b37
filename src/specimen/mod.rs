//! TODO(specimen): being written.
