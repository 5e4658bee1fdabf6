//! robocal-features: no code. Its dependencies ask for the union of the
//! features that robocal's builds (the command line, the tests, the Python
//! extension) turn on in shared crates, so that each build compiles them
//! with the same features and reuses the others' artefacts (Cargo.toml says
//! why; tests/architecture.rs keeps it complete).
