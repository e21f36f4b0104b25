//! The exact hypervolume a set of points dominates below a reference point (minimisation):
//! one or two objectives by a sweep, three by a sweep over the third keeping the two-
//! dimensional staircase with its area updated per insertion (O(n log n) plus the staircase
//! edits), four by slicing along the fourth (O(n²) three-dimensional sweeps); more by
//! recursive slicing while that stays affordable.

/// The hypervolume of `points` (each of the reference's length) below `reference`; points
/// not strictly inside the reference box add nothing. None when more than four objectives
/// would take too long.
pub fn hypervolume(points: &[Vec<f64>], reference: &[f64]) -> Option<f64> {
    let d = reference.len();
    let mut pts: Vec<Vec<f64>> = points
        .iter()
        .filter(|p| p.len() == d && p.iter().zip(reference).all(|(a, r)| a < r && a.is_finite()))
        .cloned()
        .collect();
    if pts.is_empty() {
        return Some(0.0);
    }
    if d > 4 && (pts.len() as f64).powi(d as i32 - 2) > 1e8 {
        return None;
    }
    Some(slice(&mut pts, reference))
}

fn slice(pts: &mut [Vec<f64>], r: &[f64]) -> f64 {
    let d = r.len();
    match d {
        0 => 0.0,
        1 => r[0] - pts.iter().map(|p| p[0]).fold(f64::INFINITY, f64::min),
        2 => hv2(pts, r),
        3 => hv3(pts, r),
        _ => {
            // Sweep the last objective: each slab holds the (d−1)-volume of the points below.
            pts.sort_by(|a, b| a[d - 1].total_cmp(&b[d - 1]));
            let mut total = 0.0;
            for i in 0..pts.len() {
                let top = if i + 1 < pts.len() {
                    pts[i + 1][d - 1]
                } else {
                    r[d - 1]
                };
                let thick = top - pts[i][d - 1];
                if thick <= 0.0 {
                    continue;
                }
                let mut sub: Vec<Vec<f64>> =
                    pts[..=i].iter().map(|p| p[..d - 1].to_vec()).collect();
                total += thick * slice(&mut sub, &r[..d - 1]);
            }
            total
        }
    }
}

fn hv2(pts: &mut [Vec<f64>], r: &[f64]) -> f64 {
    pts.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    let mut area = 0.0;
    let mut y_min = r[1];
    for p in pts.iter() {
        if p[1] < y_min {
            area += (r[0] - p[0]) * (y_min - p[1]);
            y_min = p[1];
        }
    }
    area
}

/// Three objectives: points by the third ascending, the staircase of the first two below.
fn hv3(pts: &mut [Vec<f64>], r: &[f64]) -> f64 {
    pts.sort_by(|a, b| a[2].total_cmp(&b[2]));
    // Staircase: x ascending, y descending, each point not dominated in (x, y).
    let mut stair: Vec<(f64, f64)> = Vec::new();
    let mut area = 0.0;
    let mut volume = 0.0;
    for i in 0..pts.len() {
        area += insert(&mut stair, pts[i][0], pts[i][1], r);
        let top = if i + 1 < pts.len() {
            pts[i + 1][2]
        } else {
            r[2]
        };
        volume += area * (top - pts[i][2]);
    }
    volume
}

/// Inserts (px, py) into the staircase; returns the area it adds below (r₀, r₁).
fn insert(stair: &mut Vec<(f64, f64)>, px: f64, py: f64, r: &[f64]) -> f64 {
    // The first point with x > px; the one before it (if any) has x ≤ px.
    let at = stair.partition_point(|q| q.0 <= px);
    let prev_y = if at > 0 { stair[at - 1].1 } else { r[1] };
    if prev_y <= py {
        return 0.0; // dominated (or equalled) by a point at or left of px
    }
    // Points at or right of px with y ≥ py are dominated by the new one: they go.
    let mut end = at;
    while end < stair.len() && stair[end].1 >= py {
        end += 1;
    }
    let next_x = if end < stair.len() {
        stair[end].0
    } else {
        r[0]
    };
    let mut added = 0.0;
    let mut x = px;
    let mut y = prev_y;
    for q in &stair[at..end] {
        added += (q.0 - x) * (y - py);
        x = q.0;
        y = q.1;
    }
    added += (next_x - x) * (y - py);
    stair.splice(at..end, [(px, py)]);
    added
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Monte-Carlo-free check: the volume of the union of boxes by inclusion–exclusion.
    fn union(points: &[Vec<f64>], r: &[f64]) -> f64 {
        let n = points.len();
        let mut total = 0.0;
        for mask in 1u32..(1 << n) {
            let mut corner = vec![f64::NEG_INFINITY; r.len()];
            let mut bits = 0;
            for (i, p) in points.iter().enumerate() {
                if mask & (1 << i) != 0 {
                    bits += 1;
                    for k in 0..r.len() {
                        corner[k] = corner[k].max(p[k]);
                    }
                }
            }
            let v: f64 = corner
                .iter()
                .zip(r)
                .map(|(c, rr)| (rr - c).max(0.0))
                .product();
            total += if bits % 2 == 1 { v } else { -v };
        }
        total
    }

    #[test]
    fn it_is_the_volume_of_the_union_of_boxes_in_one_to_five_objectives() {
        let mut s: u64 = 42;
        let mut rnd = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s % 1000) as f64 / 1000.0
        };
        for d in 1..=5 {
            for n in [1usize, 2, 5, 9, 12] {
                let pts: Vec<Vec<f64>> = (0..n).map(|_| (0..d).map(|_| rnd()).collect()).collect();
                let r = vec![1.1; d];
                let got = hypervolume(&pts, &r).expect("small");
                let want = union(&pts, &r);
                assert!(
                    (got - want).abs() <= 1e-12 * want.max(1.0),
                    "d {d} n {n}: {got} vs {want}"
                );
            }
        }
        // Points outside the box add nothing.
        assert_eq!(hypervolume(&[vec![2.0, 0.0]], &[1.0, 1.0]), Some(0.0));
    }
}
