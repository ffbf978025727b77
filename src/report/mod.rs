//! Self-contained HTML reports: sections of text, tables, PNG images (embedded as base64) and SVG charts.
//!
//! Reports are built from result records only (never from live pipeline state), so a report can be rebuilt
//! from `results.jsonl` files.

pub mod charts;
pub mod html;

pub use html::HtmlReport;
