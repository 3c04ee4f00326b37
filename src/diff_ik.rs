//! TODO(diff_ik): being written.
