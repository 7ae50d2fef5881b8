//! What the reproductions share, from `src/`: statistics over seeds (`stats::seeds`), table
//! cells and plot series (`report::cells`, `report::series`), the section's page values
//! (`section::values`, `section::compare`) and the committed files they read (`results`).

pub use crate::pages::PEER_RESULTS;
pub use crate::report::cells::{interval_cells, markdown_table};
pub use crate::report::series::{band_series, bands_series, line_series};
pub use crate::results::{peer_results_file, read_csv_table};
pub use crate::section::compare::{
    Scores, detectable_difference, detectable_values, detectable_values_unpaired, legend_label,
    power_at_gap, power_settings, profile_figure, rliable_values,
};
pub use crate::section::values::{exact, seed_count, seed_mean, seed_mean_as, seed_share};
pub use crate::stats::seeds::{
    SeedStat, block_means, ci, ci_json, ci_with_method, fmt_ci, interval_json, number_shape,
    share_ci,
};
