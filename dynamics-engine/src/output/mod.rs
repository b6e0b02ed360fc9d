//! Run outputs (architecture.md §4): `timeseries.csv`, `summary.json`, `figures/*.png`.
pub mod csv;
pub mod figures;
pub mod recovery;
pub mod seed_figures;
pub mod summary;
pub mod surfaces;

pub use self::csv::TimeSeries;
pub use self::summary::{EnergySummary, SensorStats, Skipped, StatsAccumulator, Summary};
