//! The names of the crate's fieldless choices (drawing orders, colour spaces, SVG layouts) as
//! the CLI, the plan files and the bindings spell them.

/// Gives a fieldless enum with `const ALL: [Self; N]` and `fn name(self) -> &'static str`
/// its `Display` and `FromStr` (whose error lists every name) and serde through them, so
/// that clap (through `FromStr`), plan files and the bindings all read and write one spelling.
/// `$what` names the choice in the error: "unknown {what} 'x' (expected one of: …)".
macro_rules! named_enum {
    ($ty:ty, $what:literal) => {
        impl ::std::fmt::Display for $ty {
            fn fmt(&self, f: &mut ::std::fmt::Formatter<'_>) -> ::std::fmt::Result {
                f.write_str(self.name())
            }
        }

        impl ::std::str::FromStr for $ty {
            type Err = String;
            fn from_str(s: &str) -> ::std::result::Result<Self, Self::Err> {
                Self::ALL
                    .into_iter()
                    .find(|v| v.name() == s)
                    .ok_or_else(|| {
                        let names: Vec<&str> = Self::ALL.iter().map(|v| v.name()).collect();
                        format!(
                            concat!("unknown ", $what, " '{}' (expected one of: {})"),
                            s,
                            names.join(", ")
                        )
                    })
            }
        }

        impl ::serde::Serialize for $ty {
            fn serialize<S: ::serde::Serializer>(
                &self,
                serializer: S,
            ) -> ::std::result::Result<S::Ok, S::Error> {
                serializer.serialize_str(self.name())
            }
        }

        impl<'de> ::serde::Deserialize<'de> for $ty {
            fn deserialize<D: ::serde::Deserializer<'de>>(
                deserializer: D,
            ) -> ::std::result::Result<Self, D::Error> {
                let name = <String as ::serde::Deserialize>::deserialize(deserializer)?;
                name.parse()
                    .map_err(<D::Error as ::serde::de::Error>::custom)
            }
        }
    };
}

pub(crate) use named_enum;

#[cfg(test)]
mod tests {
    use crate::orders::Order;
    use crate::palette::ColorSpace;
    use crate::svg::SvgLayers;

    /// Every name parses back to its value, displays and serialises as itself.
    fn round_trips<T>(all: &[T], name: fn(&T) -> &'static str)
    where
        T: std::str::FromStr<Err = String>
            + std::fmt::Display
            + serde::Serialize
            + serde::de::DeserializeOwned
            + PartialEq
            + std::fmt::Debug,
    {
        for v in all {
            assert_eq!(&name(v).parse::<T>().unwrap(), v);
            assert_eq!(v.to_string(), name(v));
            let json = serde_json::to_string(v).unwrap();
            assert_eq!(json, format!("\"{}\"", name(v)));
            assert_eq!(&serde_json::from_str::<T>(&json).unwrap(), v);
        }
    }

    #[test]
    fn names_round_trip_and_unknown_names_list_the_known_ones() {
        round_trips(&Order::ALL, |o| o.name());
        round_trips(&ColorSpace::ALL, |c| c.name());
        round_trips(&SvgLayers::ALL, |l| l.name());
        assert_eq!(
            "hsv".parse::<ColorSpace>().unwrap_err(),
            "unknown colour space 'hsv' (expected one of: rgb, lab)"
        );
        assert_eq!(
            "spiral".parse::<Order>().unwrap_err(),
            "unknown order 'spiral' (expected one of: layered, interleaved, random, scanline, coarse-to-fine)"
        );
    }
}
