//! How many measurements of each kind one drill may hold, whatever files they come from.
//!
//! The byte limit ([`super::Limits`]) bounds what is read, not what it becomes: a short row or a
//! bundle's few bytes of an empty item each grow into a record of tens of bytes, so a small
//! compressed file could otherwise ask for gigabytes. Each reader refuses its file at the item
//! that would pass one of these counts, naming its line (or, in a bundle, the byte of the
//! list's length), before more are built. The counts are far beyond a real drill — an hour of the `large` benchmark (60 nodes,
//! 20 scanners) has 216 000 fixes, about 4 million beacon events and 72 000 scans — and each
//! kind at its count stays under 500 MB.

use super::error::{ErrorKind, FormatError};
use crate::drill::{Drill, NodeId};

/// Every node id fits a [`NodeId`].
pub const MAX_NODES: usize = NodeId::MAX as usize + 1;
/// Position fixes (40 bytes each).
pub const MAX_FIXES: usize = 10_000_000;
/// Beacon transmissions and receptions (24 bytes each).
pub const MAX_BEACON_EVENTS: usize = 20_000_000;
/// LRS scans (about 100 bytes each, and their ranges).
pub const MAX_SCANS: usize = 4_000_000;

/// The message for a list that passes `max` items of `what` ("position fixes").
pub fn too_many(what: &str, max: usize) -> String {
    format!("more than {max} {what}, more than a drill in this viewer holds")
}

/// Refuses, at `line` of `file`, the item that would pass `max` in a drill that holds `held`
/// (those already read, from this file and the ones before it).
pub(crate) fn check(file: &str, line: u64, held: usize, max: usize, what: &str) -> Result<(), FormatError> {
    if held < max { Ok(()) } else { Err(FormatError::line(file, line, ErrorKind::TooLarge, too_many(what, max))) }
}

/// The first count `d` passes, as "4000001 scans, more than the 4000000 …", for writers: a drill
/// made here (a simulation) is not written when the readers would refuse it.
pub fn passed(d: &Drill) -> Option<String> {
    [
        (d.nodes.len(), MAX_NODES, "nodes"),
        (d.fixes.len(), MAX_FIXES, "position fixes"),
        (d.beacons.len(), MAX_BEACON_EVENTS, "beacon events"),
        (d.scans.len(), MAX_SCANS, "scans"),
    ]
    .into_iter()
    .find(|(n, max, _)| n > max)
    .map(|(n, max, what)| format!("{n} {what}, more than the {max} a drill in this viewer holds"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::drill::NodeInfo;

    #[test]
    fn the_first_count_a_drill_passes_is_named() {
        let mut d = Drill::default();
        assert_eq!(passed(&d), None);
        d.nodes = vec![NodeInfo { name: String::new(), lrs: false }; MAX_NODES];
        assert_eq!(passed(&d), None);
        d.nodes.push(NodeInfo { name: String::new(), lrs: false });
        assert_eq!(passed(&d).as_deref(), Some("65537 nodes, more than the 65536 a drill in this viewer holds"));
    }
}
