//! End-to-end tests of dasfa: one test binary, one module per topic.

mod assembly;
mod hub_beam;
mod linear;
mod lpv;
mod messages;
mod metrics;
mod model_toml;
mod nastran;
mod open_format;
mod output;
mod reduction;
mod sim;
mod specs;
mod sweep;
