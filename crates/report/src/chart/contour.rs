//! Contour lines of a gridded field (marching squares), for efficiency maps.

/// The contour of `z` at `level` as one series: 2-point segments separated by NaN (a NaN breaks
/// a line in every chart). `z[j][i]` is the value at `(x[i], y[j])`; a NaN cell (e.g. outside a
/// motor's envelope) draws nothing. Crossings are placed by linear interpolation along the edge.
pub fn contour(x: &[f64], y: &[f64], z: &[Vec<f64>], level: f64) -> (Vec<f64>, Vec<f64>) {
    let (mut xs, mut ys) = (Vec::new(), Vec::new());
    let at = |i: usize, j: usize| -> f64 {
        z.get(j)
            .and_then(|row| row.get(i))
            .copied()
            .unwrap_or(f64::NAN)
    };
    for j in 0..y.len().saturating_sub(1) {
        for i in 0..x.len().saturating_sub(1) {
            // Corners counter-clockwise from bottom left, each with its position.
            let c = [
                (x[i], y[j], at(i, j)),
                (x[i + 1], y[j], at(i + 1, j)),
                (x[i + 1], y[j + 1], at(i + 1, j + 1)),
                (x[i], y[j + 1], at(i, j + 1)),
            ];
            if c.iter().any(|p| !p.2.is_finite()) {
                continue;
            }
            let mut cross = Vec::with_capacity(4);
            for k in 0..4 {
                let (a, b) = (c[k], c[(k + 1) % 4]);
                if (a.2 < level) != (b.2 < level) {
                    let f = (level - a.2) / (b.2 - a.2);
                    cross.push((a.0 + f * (b.0 - a.0), a.1 + f * (b.1 - a.1)));
                }
            }
            // Two crossings: one segment; four (a saddle): two, pairing neighbouring edges.
            for pair in cross.chunks_exact(2) {
                xs.extend([pair[0].0, pair[1].0, f64::NAN]);
                ys.extend([pair[0].1, pair[1].1, f64::NAN]);
            }
        }
    }
    (xs, ys)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_plane_gives_a_straight_contour_where_it_crosses_the_level() {
        // z = x + y on a 3 × 3 grid over 0..2: the level 2 runs along x + y = 2.
        let g = [0.0, 1.0, 2.0];
        let z: Vec<Vec<f64>> = g
            .iter()
            .map(|y| g.iter().map(|x| x + y).collect())
            .collect();
        let (xs, ys) = contour(&g, &g, &z, 2.0);
        let pts: Vec<(f64, f64)> = xs
            .iter()
            .zip(&ys)
            .filter(|p| p.0.is_finite())
            .map(|(a, b)| (*a, *b))
            .collect();
        assert!(!pts.is_empty());
        for (a, b) in pts {
            assert!((a + b - 2.0).abs() < 1e-12, "({a}, {b}) is off x + y = 2");
        }
    }

    #[test]
    fn nan_cells_draw_nothing() {
        let g = [0.0, 1.0];
        let z = vec![vec![0.0, f64::NAN], vec![1.0, 1.0]];
        assert!(contour(&g, &g, &z, 0.5).0.is_empty());
    }
}
