//! Small enums known by name: the names the CLI, config files and JSON use for them, parsed
//! and printed one way everywhere.

/// `name()`, [`std::fmt::Display`], [`std::str::FromStr`] (the error names `$field` and the
/// names there are) and serde by name, for an enum of unit variants.
macro_rules! named_enum {
    ($t:ty, $field:literal, $what:literal, { $($v:ident => $name:literal),+ $(,)? }) => {
        impl $t {
            /// The name the CLI, config files and JSON use.
            pub fn name(self) -> &'static str {
                match self { $(Self::$v => $name),+ }
            }
        }

        impl std::fmt::Display for $t {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(self.name())
            }
        }

        impl std::str::FromStr for $t {
            type Err = $crate::ConfigError;

            fn from_str(s: &str) -> Result<Self, $crate::ConfigError> {
                match s {
                    $($name => Ok(Self::$v),)+
                    _ => Err($crate::ConfigError::invalid(
                        $field,
                        format!(concat!("unknown ", $what, " `{}`; one of {}"), s, [$($name),+].join(", ")),
                    )),
                }
            }
        }

        $crate::named::serde_by_name!($t);
    };
}

/// serde for a type with `name()` and a `FromStr` whose error is a [`crate::ConfigError`].
macro_rules! serde_by_name {
    ($t:ty) => {
        impl serde::Serialize for $t {
            fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                s.serialize_str(self.name())
            }
        }

        impl<'de> serde::Deserialize<'de> for $t {
            fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
                let s = <std::borrow::Cow<'de, str> as serde::Deserialize>::deserialize(d)?;
                s.parse().map_err(|e: $crate::ConfigError| serde::de::Error::custom(e.why()))
            }
        }
    };
}

pub(crate) use {named_enum, serde_by_name};
