//! The performance page's table of what stands between each deep reproduction and its
//! roofline bound: its products timed alone against their bound ([`super::alone`]), and the
//! CPU time beyond its products and its counted element-wise work (the rest: work the counts
//! leave out, and what the counted work loses inside the loop).

use super::data::Costs;
use super::roofline::{self, DeepRow};
use super::{fmt_time, sig3};
use crate::report::claims::Check;
use crate::report::values::Value;
use std::fmt::Write as _;

/// The markdown of the section: what is measured, and a row per deep reproduction; a
/// reproduction whose products were not timed (or were refused) says so in its row.
pub fn section(costs: Option<&Costs>) -> String {
    let mut md = String::from(
        "\n### What stands between each deep reproduction and its bound\n\nThe distance from the roofline bound has two parts that are measured apart. After each full-scale run, every shape of matrix product the reproduction ran is timed alone on one core, in the layout it ran it (rows, or the left operand given transposed for a weight gradient), on the fused kernel the networks use: the product repeats on the same operands until a trial lasts at least 2 ms, the best of 3 trials is kept, and the machine's other processes must stay under the same small share of one core as for the peak. Each shape's time per product, times its calls, summed, is the reproduction's products timed alone. What they take beyond their roofline bound is what the kernels lose even with their operands in the nearest caches. What the CPU time has beyond the products timed alone and the element-wise work at its rates is the rest: the work the counts leave out (copying and transposing weights, sampling minibatches and rollouts, losses and output heads, the random draws and the loops' own bookkeeping), and whatever the counted work loses inside the loop against its time alone, such as operands that the rest of the loop has pushed out to farther caches. The profile that would split the rest between those is not part of the run. The two parts, the products' shortfall and the rest, add up to the distance from the bound.\n\n",
    );
    md += &steadiness(costs);
    let rows = costs.map(roofline::deep_rows).unwrap_or_default();
    if rows.is_empty() {
        md += "No full-scale run has recorded a deep reproduction's costs yet, so the distance is not measured.\n";
        return md;
    }
    md += "| section | CPU time | roofline bound, one core | distance from it | products at their bound | products timed alone | alone over their bound | element-wise at its rates | the rest | its share of the CPU time | its share of the distance |\n|---|---|---|---|---|---|---|---|---|---|---|\n";
    for row in &rows {
        md += &line(row, costs);
    }
    md
}

/// Whether the machine's speed held while the run's CPU time was measured: the FMA peak before
/// the run against the one after it, where both were quiet; otherwise that it is not measured.
fn steadiness(costs: Option<&Costs>) -> String {
    match costs.and_then(|c| c.fma_peak().zip(c.fma_peak_before_flops_per_s)) {
        Some((after, before)) => format!(
            "The fused multiply-add peak, measured the same way just before the run and just after it, read {} and {} GFLOP/s: the machine's speed moved by {:.1}% over the run. A virtual machine's cores slow down when the host's other guests are busy, which none of its own processes shows, and the peak runs from registers, so it does not see their use of the shared caches and memory either: each ratio below of a run's CPU time to times measured after it carries at least that much uncertainty, and a rerun of the same code can take noticeably more or less CPU time.\n\n",
            sig3(before / 1e9),
            sig3(after / 1e9),
            100.0 * (after / before - 1.0).abs()
        ),
        None => "Whether the machine's speed held during the run is not measured: that needs a quiet fused multiply-add peak both just before the run and just after it.\n\n".to_string(),
    }
}

/// One reproduction's row; its unmeasured cells say why in words.
fn line(row: &DeepRow<'_>, costs: Option<&Costs>) -> String {
    let time = |x: Option<f64>| x.map_or_else(|| "not measured".to_string(), fmt_time);
    let pct = |x: Option<f64>| {
        x.map_or_else(
            || "not measured".to_string(),
            |v| format!("{:.0}%", 100.0 * v),
        )
    };
    let alone = match costs
        .and_then(|c| c.sections.get(row.id))
        .and_then(|s| s.products_alone.as_ref())
    {
        None => "not timed yet".to_string(),
        Some(a) => a.usable().map_or_else(
            || format!("refused: {}", a.refusal().unwrap_or_default()),
            fmt_time,
        ),
    };
    let uncounted = row.uncounted_s();
    let mut out = String::new();
    let _ = writeln!(
        out,
        "| {} | {} | {} | {} | {} | {alone} | {} | {} | {} | {} | {} |",
        row.id,
        fmt_time(row.cpu_s),
        time(row.roofline_s),
        time(row.roofline_s.map(|b| row.cpu_s - b)),
        time(row.products_s),
        row.alone_over_bound()
            .map_or_else(|| "not measured".to_string(), |r| format!("{}×", sig3(r))),
        time(row.elementwise_s),
        time(uncounted),
        pct(uncounted.map(|u| u / row.cpu_s)),
        pct(row.shortfall_share().map(|s| 1.0 - s)),
    );
    out
}

/// A claim as the page's derivation adds it: its id, its sentence with `{value}` fields, and
/// the check that decides it.
pub type Claim = (&'static str, String, Check);

/// The page's two sentences on the distance, with their values: how many deep reproductions'
/// products take longer alone than their bound, and in how many the uncounted work is the
/// larger part of the distance. Until every deep reproduction has both parts measured, each
/// says how many have.
pub fn claims(rows: &[DeepRow<'_>], values: &mut Vec<Value>) -> [Claim; 2] {
    let n = rows.len();
    let measured: Vec<&DeepRow<'_>> = rows
        .iter()
        .filter(|r| r.alone_over_bound().is_some() && r.shortfall_share().is_some())
        .collect();
    let count = |name: &str, x: usize, method: &str| Value::number(name, x as f64, "", method, 0);
    values.push(count(
        "distance.measured",
        measured.len(),
        "deep reproductions whose products were timed alone on a quiet machine and whose roofline bound is measured",
    ));
    if n == 0 || measured.len() < n {
        let open = |id: &'static str, what: &str| -> Claim {
            (
                id,
                format!(
                    "{what} is not measured yet: {{distance.measured}} of the {{roofline.deep_sections}} deep reproductions have their products timed alone and a roofline bound"
                ),
                Check::Count {
                    k: measured.len() as u64,
                    n: n as u64,
                    at_least: 0,
                    at_most: (n as u64).saturating_sub(1),
                },
            )
        };
        return [
            open(
                "deep_products_alone",
                "how close the products come to their bound when they run alone",
            ),
            open(
                "deep_distance_uncounted",
                "which part of the distance from the roofline bound is larger",
            ),
        ];
    }
    let over: Vec<f64> = measured
        .iter()
        .filter_map(|r| r.alone_over_bound())
        .collect();
    let slower = over.iter().filter(|r| **r > 1.0).count();
    let uncounted: Vec<f64> = measured
        .iter()
        .filter_map(|r| r.uncounted_s().map(|u| u / r.cpu_s))
        .collect();
    let larger = measured
        .iter()
        .filter(|r| r.shortfall_share().is_some_and(|s| s < 0.5))
        .count();
    let range =
        |values: &mut Vec<Value>, name: &str, xs: &[f64], unit: &str, scale: f64, what: &str| {
            let (lo, hi) = xs
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
                    (a.min(*x), b.max(*x))
                });
            let digits = if unit == "%" { 0 } else { 2 };
            values.push(Value::number(
                &format!("{name}_min"),
                scale * lo,
                unit,
                &format!("smallest {what}"),
                digits,
            ));
            values.push(Value::number(
                &format!("{name}_max"),
                scale * hi,
                unit,
                &format!("largest {what}"),
                digits,
            ));
        };
    values.push(count(
        "distance.alone_slower",
        slower,
        "deep reproductions whose products, timed alone, take longer than their roofline bound",
    ));
    range(
        values,
        "distance.alone_over",
        &over,
        "×",
        1.0,
        "of the deep reproductions' products timed alone over their roofline bound",
    );
    values.push(count("distance.uncounted_larger", larger, "deep reproductions in which the rest (CPU time beyond the products timed alone and the element-wise work at its rates) is more than half of the CPU time beyond the roofline bound"));
    range(
        values,
        "distance.uncounted_share",
        &uncounted,
        "%",
        100.0,
        "share of a deep reproduction's CPU time beyond its products timed alone and its element-wise work at its rates",
    );
    let quantified = |k: usize, every: &str, none: &str, some: &str| -> (String, Check) {
        if k == n {
            (every.to_string(), Check::all(k, n))
        } else if k == 0 {
            (none.to_string(), Check::none(k, n))
        } else {
            (some.to_string(), Check::count(k, n, 1, n - 1))
        }
    };
    let (alone, alone_check) = quantified(
        slower,
        "the products of every one of the {roofline.deep_sections} deep reproductions take longer than their roofline bound",
        "the products of none of the {roofline.deep_sections} deep reproductions take longer than their roofline bound",
        "the products of {distance.alone_slower} of the {roofline.deep_sections} deep reproductions take longer than their roofline bound, and the others' do not",
    );
    let (part, part_check) = quantified(
        larger,
        "in every one of the {roofline.deep_sections} deep reproductions, the rest is the larger part of the distance from the bound",
        "in every one of the {roofline.deep_sections} deep reproductions, the products' own shortfall is the larger part of the distance from the bound, not the rest",
        "in {distance.uncounted_larger} of the {roofline.deep_sections} deep reproductions the rest is the larger part of the distance from the bound, and in the others the products' own shortfall is",
    );
    [
        (
            "deep_products_alone",
            format!(
                "timed alone, one shape at a time, {alone} (from {{distance.alone_over_min}}× to {{distance.alone_over_max}}× it)"
            ),
            alone_check,
        ),
        (
            "deep_distance_uncounted",
            format!(
                "{part}; that work takes from {{distance.uncounted_share_min}}% to {{distance.uncounted_share_max}}% of their CPU time"
            ),
            part_check,
        ),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(alone: Option<f64>) -> DeepRow<'static> {
        DeepRow {
            id: "13.7.2",
            cpu_s: 300.0,
            flop_s: Some(80.0),
            products_s: Some(100.0),
            elementwise_s: Some(50.0),
            roofline_s: Some(150.0),
            alone_s: alone,
        }
    }

    /// 300 s against a 150 s bound: products alone 180 s (1.8× their 100 s), so the kernels
    /// lose 80 s and the uncounted work is 300 − 180 − 50 = 70 s, 23% of the CPU time and
    /// 47% of the 150 s distance.
    #[test]
    fn the_distance_splits_into_the_products_shortfall_and_the_uncounted_work() {
        let r = row(Some(180.0));
        assert_eq!(r.alone_over_bound(), Some(1.8));
        assert_eq!(r.uncounted_s(), Some(70.0));
        assert!((r.shortfall_share().unwrap() - 80.0 / 150.0).abs() < 1e-12);
        let l = line(&r, None);
        assert!(
            l.contains("| 13.7.2 | 300 s | 150 s | 150 s | 100 s | not timed yet | 1.80× | 50.0 s | 70.0 s | 23% | 47% |"),
            "{l}"
        );
    }

    /// Without the products timed alone, the parts are not measured, and none is made up.
    #[test]
    fn untimed_products_leave_the_parts_unmeasured() {
        let r = row(None);
        assert!(r.alone_over_bound().is_none() && r.uncounted_s().is_none());
        assert!(r.shortfall_share().is_none());
        let l = line(&r, None);
        assert_eq!(l.matches("not measured").count(), 4, "{l}");
        assert!(section(None).contains("not measured"));
    }

    /// The peak before and after the run give the drift; without the one before, it is not
    /// measured.
    #[test]
    fn the_drift_of_the_peak_over_the_run_is_stated() {
        let mut c = Costs {
            fma_peak_flops_per_s: Some(95e9),
            fma_peak_before_flops_per_s: Some(100e9),
            ..Costs::default()
        };
        let s = steadiness(Some(&c));
        assert!(
            s.contains("read 100 and 95.0 GFLOP/s") && s.contains("moved by 5.0%"),
            "{s}"
        );
        c.fma_peak_before_flops_per_s = None;
        assert!(steadiness(Some(&c)).contains("is not measured"));
    }
}
