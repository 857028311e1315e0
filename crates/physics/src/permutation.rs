//! Reordering arrays in place by a permutation: the engine stores particles in cell order and
//! moves every per-particle array, its queue's included, with one routine.

/// Reorder `v` in place so that `v[new]` becomes the old `v[old_of_new[new]]`, following the
/// permutation's cycles; `done` is scratch of the same length.
pub fn permute<T: Copy>(v: &mut [T], old_of_new: &[u32], done: &mut [bool]) {
    done.fill(false);
    for start in 0..v.len() {
        if done[start] {
            continue;
        }
        let first = v[start];
        let mut at = start;
        loop {
            done[at] = true;
            let from = old_of_new[at] as usize;
            if from == start {
                v[at] = first;
                break;
            }
            v[at] = v[from];
            at = from;
        }
    }
}
