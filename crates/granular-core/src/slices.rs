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

/// The pieces of `slice` at the given ascending, disjoint ranges.
pub(crate) fn pick<'a, T>(
    mut slice: &'a mut [T],
    ranges: &[std::ops::Range<usize>],
) -> Vec<&'a mut [T]> {
    let mut out = Vec::with_capacity(ranges.len());
    let mut offset = 0;
    for r in ranges {
        let rest = std::mem::take(&mut slice);
        let (_, tail) = rest.split_at_mut(r.start - offset);
        let (piece, tail) = tail.split_at_mut(r.end - r.start);
        out.push(piece);
        slice = tail;
        offset = r.end;
    }
    out
}
