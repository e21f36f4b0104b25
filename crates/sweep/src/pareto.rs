//! Exact Pareto front (minimisation) of many points. Up to four objectives in O(n log² n): sort
//! lexicographically, so every dominator of a point comes before it, then divide and conquer
//! on that order, answering "is some earlier point ≤ in objectives 2–4" with a sweep over
//! objective 2 and a prefix-minimum Fenwick tree over the ranks of objective 3 holding objective 4.

/// The front of points with `k` objectives each, flat (`keys[i * k..(i + 1) * k]`): up to four
/// by [`front_mask`] (padded with a constant objective, which changes no dominance), more by
/// a sorted cull against the front so far, O(n · front · k).
pub fn front_mask_k(keys: &[f64], k: usize) -> Vec<bool> {
    if k == 0 {
        return Vec::new();
    }
    let n = keys.len() / k;
    let key = |i: usize| &keys[i * k..(i + 1) * k];
    if k <= 4 {
        let padded: Vec<[f64; 4]> = (0..n)
            .map(|i| std::array::from_fn(|j| key(i).get(j).copied().unwrap_or(0.0)))
            .collect();
        return front_mask(&padded);
    }
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| {
        key(a)
            .iter()
            .zip(key(b))
            .map(|(x, y)| x.total_cmp(y))
            .find(|o| o.is_ne())
            .unwrap_or(std::cmp::Ordering::Equal)
            .then(a.cmp(&b))
    });
    // In this order every dominator (and an identical earlier point) comes first.
    let mut on = vec![false; n];
    let mut front: Vec<usize> = Vec::new();
    for &i in &order {
        let dominated = front
            .iter()
            .any(|&j| key(j).iter().zip(key(i)).all(|(a, b)| a <= b));
        if !dominated {
            on[i] = true;
            front.push(i);
        }
    }
    on
}

/// True for the points no other point dominates (identical points: the first one is kept).
pub fn front_mask(keys: &[[f64; 4]]) -> Vec<bool> {
    let n = keys.len();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| {
        keys[a]
            .iter()
            .zip(&keys[b])
            .map(|(x, y)| x.total_cmp(y))
            .find(|o| o.is_ne())
            .unwrap_or(std::cmp::Ordering::Equal)
            .then(a.cmp(&b))
    });
    let mut on_front = vec![true; n];
    // Exact duplicates: the later copies are dominated-equivalent; keep the first.
    let mut unique = Vec::with_capacity(n);
    for (k, &i) in order.iter().enumerate() {
        if k > 0 && keys[order[k - 1]] == keys[i] {
            on_front[i] = false;
        } else {
            unique.push(i);
        }
    }
    // Ranks of objective 3 for the tree.
    let mut by3: Vec<usize> = unique.clone();
    by3.sort_by(|&a, &b| keys[a][2].total_cmp(&keys[b][2]));
    let mut rank3 = vec![0usize; n];
    let mut r = 0;
    for (k, &i) in by3.iter().enumerate() {
        if k > 0 && keys[by3[k - 1]][2] != keys[i][2] {
            r += 1;
        }
        rank3[i] = r;
    }
    let mut tree = vec![f64::INFINITY; r + 2];
    let mut dominated = vec![false; n];
    cdq(&mut unique, keys, &rank3, &mut tree, &mut dominated);
    for i in 0..n {
        if dominated[i] {
            on_front[i] = false;
        }
    }
    on_front
}

fn cdq(
    seq: &mut [usize],
    keys: &[[f64; 4]],
    rank3: &[usize],
    tree: &mut [f64],
    dominated: &mut [bool],
) {
    let n = seq.len();
    if n < 2 {
        return;
    }
    let mid = n / 2;
    {
        let (left, right) = seq.split_at_mut(mid);
        cdq(left, keys, rank3, tree, dominated);
        cdq(right, keys, rank3, tree, dominated);
    }
    // Both halves are now sorted by objective 2 (merge order below); earlier = left half.
    let (left, right) = seq.split_at(mid);
    let mut touched = Vec::new();
    let mut li = 0;
    for &p in right {
        while li < left.len() && keys[left[li]][1] <= keys[p][1] {
            let q = left[li];
            let mut k = rank3[q] + 1;
            while k < tree.len() {
                if keys[q][3] < tree[k] {
                    tree[k] = keys[q][3];
                }
                touched.push(k);
                k += k & k.wrapping_neg();
            }
            li += 1;
        }
        let mut k = rank3[p] + 1;
        let mut best = f64::INFINITY;
        while k > 0 {
            best = best.min(tree[k]);
            k -= k & k.wrapping_neg();
        }
        if best <= keys[p][3] {
            dominated[p] = true;
        }
    }
    for k in touched {
        tree[k] = f64::INFINITY;
    }
    // Merge the halves by objective 2 so the caller sees a sorted sequence.
    let mut merged: Vec<usize> = Vec::with_capacity(n);
    let (mut a, mut b) = (0, mid);
    while a < mid || b < n {
        if b >= n || (a < mid && keys[seq[a]][1] <= keys[seq[b]][1]) {
            merged.push(seq[a]);
            a += 1;
        } else {
            merged.push(seq[b]);
            b += 1;
        }
    }
    seq.copy_from_slice(&merged);
}

#[cfg(test)]
mod tests {
    use super::{front_mask, front_mask_k};

    #[test]
    fn any_number_of_objectives_matches_the_definition() {
        let mut s: u64 = 11;
        let mut rnd = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s % 6) as f64
        };
        for k in [1usize, 2, 3, 5, 6] {
            for n in [1usize, 3, 50, 400] {
                let keys: Vec<f64> = (0..n * k).map(|_| rnd()).collect();
                let got = front_mask_k(&keys, k);
                let key = |i: usize| &keys[i * k..(i + 1) * k];
                for (i, &on) in got.iter().enumerate() {
                    let dominated = (0..n).any(|j| {
                        j != i
                            && key(j).iter().zip(key(i)).all(|(a, b)| a <= b)
                            && (key(j) != key(i) || j < i)
                    });
                    assert_eq!(on, !dominated, "k {k}, n {n}, point {i}");
                }
            }
        }
    }

    fn naive(keys: &[[f64; 4]]) -> Vec<bool> {
        (0..keys.len())
            .map(|i| {
                !(0..keys.len()).any(|j| {
                    j != i
                        && ((keys[j].iter().zip(&keys[i]).all(|(a, b)| a <= b)
                            && keys[j] != keys[i])
                            || (keys[j] == keys[i] && j < i))
                })
            })
            .collect()
    }

    #[test]
    fn matches_the_quadratic_definition() {
        let mut s: u64 = 7;
        let mut rnd = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s % 10) as f64
        };
        for n in [1, 2, 5, 40, 300] {
            let keys: Vec<[f64; 4]> = (0..n).map(|_| [rnd(), rnd(), rnd(), rnd()]).collect();
            assert_eq!(front_mask(&keys), naive(&keys), "n = {n}");
        }
    }
}
