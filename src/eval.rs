//! Map evaluation against the ground truth.
