//! Nothing to build: the build-dependencies in Cargo.toml only ask for the
//! features that robocal's builds share on the host's side (proc macros).

fn main() {}
