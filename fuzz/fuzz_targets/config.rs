//! Configuration parsing and checking (`Setup::new`: YAML, units,
//! parameter ids, options, and the files the configuration names) on
//! arbitrary text.
//! Oracle: no panic; every failure is an error value.
#![no_main]

use libfuzzer_sys::fuzz_target;

#[path = "common.rs"]
mod common;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let _ = robocal_pipeline::config::schema::parse(text);
    let (config, csv) = common::split(text);
    let (_dir, path) = common::scratch(config, csv);
    let _ = robocal_pipeline::ConfigFile::read(&path).and_then(robocal_pipeline::Setup::new);
});
