//! Run outputs (architecture.md §4): `timeseries.csv`, `summary.json`, `figures/*.png`.
pub mod csv;
pub mod figures;
pub mod summary;

pub use self::csv::TimeSeries;
pub use self::summary::{EnergySummary, SensorStats, Skipped, StatsAccumulator, Summary};
