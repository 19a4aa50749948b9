//! The filter flags of `denoise` and `stream`, made from the engine's parameter table
//! ([`gyroarray::filter::params::PARAMETERS`]): one flag per parameter, its help, value name,
//! default and values from its row.

use clap::{Arg, ArgAction, ArgMatches, Args, Command, FromArgMatches};
use gyroarray::filter::params::{Kind, PARAMETERS, Parameter};

/// The values of the filter flags, by the parameters' keys: what was given, else the table's
/// default (None where a parameter has neither: the method's own default applies).
#[derive(Debug, Clone, Default)]
pub struct FilterArgs {
    values: Vec<(&'static Parameter, Option<String>)>,
}

impl FilterArgs {
    /// The value of `key` as text (`true`/`false` for a flag), None when not given and
    /// without a default.
    pub fn get(&self, key: &str) -> Option<&str> {
        self.values.iter().find(|(p, _)| p.key == key).and_then(|(_, v)| v.as_deref())
    }

    /// Whether the flag `key` is set.
    pub fn flag(&self, key: &str) -> bool {
        self.get(key) == Some("true")
    }

    /// The number `key`, when given (or defaulted).
    pub fn number(&self, key: &str) -> Option<f64> {
        self.get(key).and_then(|v| v.parse().ok())
    }

    /// The count `key`, when given (or defaulted).
    pub fn count(&self, key: &str) -> Option<usize> {
        self.get(key).and_then(|v| v.parse().ok())
    }

    /// Every parameter with its value, in table order.
    pub fn values(&self) -> impl Iterator<Item = (&'static Parameter, Option<&str>)> {
        self.values.iter().map(|(p, v)| (*p, v.as_deref()))
    }
}

/// The flag of a parameter: `--key-with-dashes`.
fn arg(p: &'static Parameter) -> Arg {
    let mut a = Arg::new(p.key).long(p.key.replace('_', "-")).help(p.help);
    if let Some(v) = p.value_name {
        a = a.value_name(v);
    }
    a = match p.kind {
        Kind::Flag => a.action(ArgAction::SetTrue),
        Kind::Choice(names) => a.value_parser(clap::builder::PossibleValuesParser::new(names)),
        Kind::Name => a.value_parser(clap::value_parser!(String)),
        Kind::Number => a.value_parser(clap::value_parser!(f64)),
        Kind::Count => a.value_parser(clap::value_parser!(usize)),
        _ => a,
    };
    if p.value_name.is_none() && p.kind != Kind::Flag {
        a = a.value_name(p.key.to_uppercase());
    }
    match p.default {
        Some(d) if p.kind != Kind::Flag => a.default_value(d),
        _ => a,
    }
}

impl Args for FilterArgs {
    fn augment_args(cmd: Command) -> Command {
        PARAMETERS.iter().fold(cmd, |cmd, p| cmd.arg(arg(p)))
    }

    fn augment_args_for_update(cmd: Command) -> Command {
        Self::augment_args(cmd)
    }
}

impl FromArgMatches for FilterArgs {
    fn from_arg_matches(m: &ArgMatches) -> Result<Self, clap::Error> {
        let values = PARAMETERS
            .iter()
            .map(|p| {
                let v = match p.kind {
                    Kind::Flag => Some(m.get_flag(p.key).to_string()),
                    Kind::Number => m.get_one::<f64>(p.key).map(f64::to_string),
                    Kind::Count => m.get_one::<usize>(p.key).map(usize::to_string),
                    _ => m.get_one::<String>(p.key).cloned(),
                };
                (p, v)
            })
            .collect();
        Ok(Self { values })
    }

    fn update_from_arg_matches(&mut self, m: &ArgMatches) -> Result<(), clap::Error> {
        *self = Self::from_arg_matches(m)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;
    use gyroarray::filter::FilterSpec;
    use gyroarray::filter::params::{Scope, parameters};

    #[derive(Parser)]
    struct Denoise {
        #[command(flatten)]
        args: crate::denoise::Args,
    }

    fn parse(argv: &[&str]) -> crate::denoise::Args {
        let argv: Vec<&str> = std::iter::once("denoise").chain(argv.iter().copied()).collect();
        Denoise::try_parse_from(&argv).unwrap_or_else(|e| panic!("{argv:?}: {e}")).args
    }

    /// Every row of the table is a flag of `denoise` that reaches the filter: given its
    /// example, the spec the flags build is the method's with that value (or, for a tuning
    /// setting, the flag's value is the example).
    #[test]
    fn every_parameter_is_a_flag_that_reaches_the_filter() {
        for method in gyroarray::filter::METHODS {
            for p in parameters(method) {
                let flag = format!("--{}", p.key.replace('_', "-"));
                let mut argv = vec!["--method", method, flag.as_str()];
                if p.kind != Kind::Flag {
                    argv.push(p.example);
                }
                let args = parse(&argv);
                match p.scope {
                    Scope::Spec => {
                        let mut want = FilterSpec::named(method).expect("a method");
                        want.set(p.key, p.example).expect("the example is valid");
                        let got = crate::denoise::spec(&args).unwrap_or_else(|e| panic!("{argv:?}: {}", e.error));
                        assert_eq!(got, want, "{argv:?}");
                    }
                    _ => assert_eq!(args.params.get(p.key), Some(p.example), "{argv:?}"),
                }
            }
            // Without flags: the method's own defaults.
            let args = parse(&["--method", method]);
            let got = crate::denoise::spec(&args).unwrap_or_else(|e| panic!("{method}: {}", e.error));
            assert_eq!(got, FilterSpec::named(method).expect("a method"), "{method}");
        }
    }

    /// Every flag of `denoise` is a row of the table, or one of the reading, model and
    /// output flags: a filter parameter cannot be added to the CLI alone.
    #[test]
    fn every_filter_flag_is_a_row_of_the_table() {
        use clap::CommandFactory;
        let reading: Vec<String> =
            crate::input::CsvArgs::augment_args(crate::input::RawArgs::augment_args(Command::new("r")))
                .get_arguments()
                .map(|a| a.get_id().to_string())
                .collect();
        let others = [
            "files",
            "method",
            "model",
            "output_format",
            "output",
            "start",
            "end",
            "plot",
            "faults",
            "no_screen",
            "help",
        ];
        for a in Denoise::command().get_arguments() {
            let id = a.get_id().as_str();
            if reading.iter().any(|r| r == id) || others.contains(&id) {
                continue;
            }
            let row = gyroarray::filter::params::parameter(id).unwrap_or_else(|| panic!("--{id} is not in the table"));
            assert_eq!(a.get_help().map(|h| h.to_string()).as_deref(), Some(row.help), "{id}");
        }
    }
}
