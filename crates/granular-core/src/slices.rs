//! Disjoint mutable pieces of one slice, for handing to parallel work.

/// Splits `slice` into consecutive pieces at the given end offsets (ascending, relative to the
/// slice's start; the last one its length).
pub(crate) fn split_at_ends<'a, T>(mut slice: &'a mut [T], ends: &[usize]) -> Vec<&'a mut [T]> {
    let mut out = Vec::with_capacity(ends.len());
    let mut offset = 0;
    for &end in ends {
        let (head, tail) = slice.split_at_mut(end - offset);
        out.push(head);
        slice = tail;
        offset = end;
    }
    out
}
