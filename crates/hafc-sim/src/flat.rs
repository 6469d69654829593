//! Records flattened to numbers: the [`Flat`] trait and `signals!`, which
//! declares a struct of signals with serde's `Serialize` and [`Flat`]
//! derived from one list of fields. [`Flat::names`] gives the dotted field
//! paths (`plant.theta_m`, `plant.z[0]`, the JSON paths joined by `.`) and
//! [`Flat::push`] the values in the same order (booleans as 0/1), without
//! allocating per sample.

/// A signal value flattened to numbers.
pub trait Flat {
    /// Appends the dotted names of its numbers below `prefix`.
    fn names(prefix: &str, out: &mut Vec<String>);
    /// Appends its numbers, in the order of [`Flat::names`].
    fn push(&self, out: &mut Vec<f64>);
}

macro_rules! scalar {
    ($($t:ty),*) => {$(
        impl Flat for $t {
            fn names(prefix: &str, out: &mut Vec<String>) {
                out.push(prefix.to_string());
            }
            fn push(&self, out: &mut Vec<f64>) {
                out.push(f64::from(*self));
            }
        }
    )*};
}
scalar!(f64, u32, u8);

impl Flat for bool {
    fn names(prefix: &str, out: &mut Vec<String>) {
        out.push(prefix.to_string());
    }
    fn push(&self, out: &mut Vec<f64>) {
        out.push(if *self { 1.0 } else { 0.0 });
    }
}

impl<const N: usize> Flat for [f64; N] {
    fn names(prefix: &str, out: &mut Vec<String>) {
        out.extend((0..N).map(|i| format!("{prefix}[{i}]")));
    }
    fn push(&self, out: &mut Vec<f64>) {
        out.extend_from_slice(self);
    }
}

/// `prefix.field`, or `field` at the root.
pub(crate) fn join(prefix: &str, field: &str) -> String {
    if prefix.is_empty() {
        field.to_string()
    } else {
        format!("{prefix}.{field}")
    }
}

/// A struct of signals, with serde's `Serialize` and [`Flat`] derived from
/// one list of fields.
macro_rules! signals {
    ($(#[$m:meta])* pub struct $name:ident { $($(#[$fm:meta])* pub $f:ident: $t:ty,)* }) => {
        $(#[$m])*
        #[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
        pub struct $name { $($(#[$fm])* pub $f: $t,)* }

        impl $crate::flat::Flat for $name {
            fn names(prefix: &str, out: &mut Vec<String>) {
                $(<$t as $crate::flat::Flat>::names(
                    &$crate::flat::join(prefix, stringify!($f)), out);)*
            }
            fn push(&self, out: &mut Vec<f64>) {
                $($crate::flat::Flat::push(&self.$f, out);)*
            }
        }
    };
}
pub(crate) use signals;
