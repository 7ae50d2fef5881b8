//! Finite-difference gradient checks: central differences against an analytic gradient.

/// The central-difference gradient (f(x + h·e_i) − f(x − h·e_i)) / 2h for every coordinate i
/// of `x`; `f` receives the perturbed copy of `x`.
pub fn numeric_gradient(x: &[f64], h: f64, mut f: impl FnMut(&[f64]) -> f64) -> Vec<f64> {
    let mut xp = x.to_vec();
    (0..x.len())
        .map(|i| {
            xp[i] = x[i] + h;
            let up = f(&xp);
            xp[i] = x[i] - h;
            let down = f(&xp);
            xp[i] = x[i];
            (up - down) / (2.0 * h)
        })
        .collect()
}

/// The largest coordinate-wise relative error between `analytic` and `numeric`, where a pair
/// (a, n) has error |a − n| / max(|a| + |n|, `floor`). `floor` is the gradient size below
/// which the absolute error is what matters (the central difference's own cancellation error
/// is about 1e-16·|f|/h in f64).
pub fn max_relative_error(analytic: &[f64], numeric: &[f64], floor: f64) -> f64 {
    assert_eq!(analytic.len(), numeric.len(), "gradcheck: shapes");
    analytic
        .iter()
        .zip(numeric)
        .map(|(a, n)| (a - n).abs() / (a.abs() + n.abs()).max(floor))
        .fold(0.0, f64::max)
}

/// The norm-wise relative error ‖a − n‖₂ / (‖a‖₂ + ‖n‖₂): the measure for f32 checks of
/// ReLU networks, where a step of h can cross a few kinks and spoil single coordinates.
pub fn norm_relative_error(analytic: &[f64], numeric: &[f64]) -> f64 {
    assert_eq!(analytic.len(), numeric.len(), "gradcheck: shapes");
    let norm = |v: &mut dyn Iterator<Item = f64>| v.map(|x| x * x).sum::<f64>().sqrt();
    let diff = norm(&mut analytic.iter().zip(numeric).map(|(a, n)| a - n));
    let scale = norm(&mut analytic.iter().copied()) + norm(&mut numeric.iter().copied());
    if scale == 0.0 { 0.0 } else { diff / scale }
}
