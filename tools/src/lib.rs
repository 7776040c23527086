//! What the development tools share: the command-line conventions of every binary.
//!
//! - Bad arguments: ONE line `error: …` on standard error naming the argument and the
//!   value, exit code 2, before any work ([`cli::parse`], [`cli::usage_error`]).
//! - `--help` and `--version` print to standard output and exit 0.
//! - A run that fails: `error: <reason>` and exit code 1 ([`cli::run_failed`]).

pub mod cli {
    use std::process::ExitCode;

    use clap::error::ErrorKind;

    /// The exit code of a bad command line.
    pub const USAGE_EXIT: u8 = 2;

    /// Parses the command line, or ends the process: help and version on standard output
    /// with exit 0, any other error as one line on standard error with exit 2.
    pub fn parse<T: clap::Parser>() -> T {
        match T::try_parse() {
            Ok(args) => args,
            Err(e) => match e.kind() {
                ErrorKind::DisplayHelp | ErrorKind::DisplayVersion => e.exit(),
                _ => usage_error(one_line(&e)),
            },
        }
    }

    /// Prints `error: {message}` and exits 2 (a bad argument, found before any work).
    pub fn usage_error(message: impl std::fmt::Display) -> ! {
        eprintln!("error: {message}");
        std::process::exit(USAGE_EXIT.into())
    }

    /// Prints `error: {reason}` and returns exit code 1 (the run itself failed).
    pub fn run_failed(reason: impl std::fmt::Display) -> ExitCode {
        eprintln!("error: {reason}");
        ExitCode::FAILURE
    }

    /// clap's message without its usage block and tips, on one line and without the
    /// leading "error: ": e.g. `invalid value '-1' for '--steps <N>': must be >= 1`.
    pub fn one_line(e: &clap::Error) -> String {
        let text = e.render().to_string();
        let mut parts = Vec::new();
        for line in text.lines().map(str::trim) {
            if line.is_empty() {
                if parts.is_empty() {
                    continue;
                }
                break;
            }
            if line.starts_with("Usage:") || line.starts_with("For more information") {
                break;
            }
            parts.push(line);
        }
        let joined = parts.join(" ");
        joined.strip_prefix("error: ").unwrap_or(&joined).to_string()
    }

    fn number(s: &str) -> Result<f64, String> {
        let x: f64 = s.trim().parse().map_err(|_| "not a number".to_string())?;
        if x.is_finite() {
            Ok(x)
        } else {
            Err("not a finite number".into())
        }
    }

    /// A finite number.
    pub fn finite(s: &str) -> Result<f64, String> {
        number(s)
    }

    /// A finite number > 0.
    pub fn positive(s: &str) -> Result<f64, String> {
        let x = number(s)?;
        if x > 0.0 {
            Ok(x)
        } else {
            Err("must be > 0".into())
        }
    }

    /// A finite number >= 0.
    pub fn non_negative(s: &str) -> Result<f64, String> {
        let x = number(s)?;
        if x >= 0.0 {
            Ok(x)
        } else {
            Err("must be >= 0".into())
        }
    }

    /// A whole number >= 1.
    pub fn count(s: &str) -> Result<usize, String> {
        let n: usize = s.trim().parse().map_err(|_| "not a whole number".to_string())?;
        if n >= 1 {
            Ok(n)
        } else {
            Err("must be >= 1".into())
        }
    }

    /// The three aerodynamic models, as the model description names them.
    #[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
    pub enum ModelName {
        #[value(name = "quasi_steady")]
        QuasiSteady,
        #[value(name = "petot")]
        Petot,
        #[value(name = "modified")]
        Modified,
    }

    impl ModelName {
        /// The name on the command line and in the model description.
        pub fn as_str(self) -> &'static str {
            match self {
                ModelName::QuasiSteady => "quasi_steady",
                ModelName::Petot => "petot",
                ModelName::Modified => "modified",
            }
        }
    }

    /// How the FMU gets the rates of its inputs (`rates` in the model description).
    #[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
    pub enum RatesName {
        /// Exact rates set as inputs.
        #[value(name = "inputs")]
        Inputs,
        /// Estimated from the input samples.
        #[value(name = "differentiate")]
        Differentiate,
    }

    #[cfg(test)]
    mod tests {
        use super::*;
        use clap::Parser;

        #[derive(Parser, Debug)]
        struct Demo {
            #[arg(long, value_parser = positive, allow_negative_numbers = true)]
            step: Option<f64>,
            #[arg(long, value_parser = count)]
            steps: Option<usize>,
            #[arg(long)]
            out: String,
        }

        fn error_line(args: &[&str]) -> String {
            let e = Demo::try_parse_from(args).unwrap_err();
            one_line(&e)
        }

        /// Truth: the value and the argument appear on the one line.
        #[test]
        fn one_line_names_argument_and_value() {
            let line = error_line(&["demo", "--out", "x", "--step", "-1"]);
            assert!(!line.contains('\n'), "{line}");
            assert!(line.contains("--step") && line.contains("-1") && line.contains("must be > 0"), "{line}");
            let line = error_line(&["demo", "--out", "x", "--steps", "0"]);
            assert!(line.contains("--steps") && line.contains("'0'") && line.contains(">= 1"), "{line}");
            let line = error_line(&["demo", "--out", "x", "--frobnicate"]);
            assert!(line.contains("--frobnicate") && !line.contains('\n'), "{line}");
            let line = error_line(&["demo"]);
            assert!(line.contains("--out") && !line.contains('\n'), "{line}");
        }

        #[test]
        fn value_parsers() {
            assert_eq!(positive("0.5"), Ok(0.5));
            assert!(positive("0").is_err() && positive("nan").is_err() && positive("inf").is_err());
            assert_eq!(non_negative("0"), Ok(0.0));
            assert!(non_negative("-1e-9").is_err());
            assert_eq!(finite("-90"), Ok(-90.0));
            assert_eq!(count("3"), Ok(3));
            assert!(count("0").is_err() && count("2.5").is_err());
        }
    }
}
