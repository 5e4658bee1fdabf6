//! `robocal`: kinematic calibration of serial robot arms (see the library
//! `robocal_cli` for the commands and exit codes).

fn main() -> std::process::ExitCode {
    robocal_cli::main_entry()
}
