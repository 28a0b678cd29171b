//! Which integrator renders: parsed once from its name (the command line's or the scene's
//! `Integrator` directive), then matched on, never compared as a string.

use super::integrator::Integrator;
use super::{metropolis, samples};
use std::fmt;
use std::str::FromStr;

/// The integrators [`super::render`] knows (each one's [`Integrator`]: [`IntegratorKind::integrator`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum IntegratorKind {
    /// Path tracing ([`crate::integrators::path`]).
    Path,
    /// Bidirectional path tracing ([`crate::integrators::bdpt`]).
    Bdpt,
    /// Veach's path-space Metropolis light transport ([`crate::integrators::mlt`]).
    Mlt,
    /// Kelemen's primary-sample-space MLT ([`crate::integrators::pssmlt`]).
    Pssmlt,
    /// Hachisuka's multiplexed MLT ([`crate::integrators::mmlt`]).
    Mmlt,
}

impl IntegratorKind {
    /// Every integrator, in the order the help lists them.
    pub const ALL: [IntegratorKind; 5] = [
        IntegratorKind::Path,
        IntegratorKind::Bdpt,
        IntegratorKind::Mlt,
        IntegratorKind::Pssmlt,
        IntegratorKind::Mmlt,
    ];

    /// The name on the command line, in scenes, stats and partial films.
    pub fn name(self) -> &'static str {
        match self {
            IntegratorKind::Path => "path",
            IntegratorKind::Bdpt => "bdpt",
            IntegratorKind::Mlt => "mlt",
            IntegratorKind::Pssmlt => "pssmlt",
            IntegratorKind::Mmlt => "mmlt",
        }
    }

    /// True for the integrators driven by Markov chains ([`crate::chain::driver`]): a bootstrap, chains,
    /// mutations per pixel.
    pub fn is_chain(self) -> bool {
        matches!(
            self,
            IntegratorKind::Mlt | IntegratorKind::Pssmlt | IntegratorKind::Mmlt
        )
    }

    /// The integrator itself, as the driver runs it: the one place where a kind chooses code.
    pub fn integrator(self) -> &'static dyn Integrator {
        match self {
            IntegratorKind::Path => &samples::PathTracer,
            IntegratorKind::Bdpt => &samples::Bdpt,
            IntegratorKind::Mlt => &metropolis::Mlt,
            IntegratorKind::Pssmlt => &metropolis::Pssmlt,
            IntegratorKind::Mmlt => &metropolis::Mmlt,
        }
    }

    /// The known names, comma-separated (for messages).
    pub fn known() -> String {
        IntegratorKind::ALL.map(|k| k.name()).join(", ")
    }
}

impl fmt::Display for IntegratorKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// pbrt-v3's name of its path tracer with participating media, which parses as
/// [`IntegratorKind::Path`] (the path tracer handles media whenever the scene has them).
pub const VOLPATH: &str = "volpath";

/// A name that is not an integrator's.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct UnknownIntegrator(pub String);

impl fmt::Display for UnknownIntegrator {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "unknown integrator \"{}\" (known: {})",
            self.0,
            IntegratorKind::known()
        )
    }
}

impl std::error::Error for UnknownIntegrator {}

impl FromStr for IntegratorKind {
    type Err = UnknownIntegrator;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        // pbrt-v3's path tracer with media: here the path tracer renders media itself.
        if s == VOLPATH {
            return Ok(IntegratorKind::Path);
        }
        IntegratorKind::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| UnknownIntegrator(s.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_unknown_ones_are_refused() {
        for k in IntegratorKind::ALL {
            assert_eq!(k.name().parse::<IntegratorKind>(), Ok(k));
            assert_eq!(k.integrator().kind(), k);
        }
        assert_eq!(
            IntegratorKind::ALL.iter().filter(|k| k.is_chain()).count(),
            3,
            "mlt, pssmlt and mmlt run chains"
        );
        assert_eq!("volpath".parse::<IntegratorKind>(), Ok(IntegratorKind::Path));
        let e = "whitted".parse::<IntegratorKind>().unwrap_err();
        assert!(e.to_string().contains("path, bdpt, mlt, pssmlt, mmlt"), "{e}");
    }
}
