//! Names of every algorithm of the toolkit, and how to build each one from a
//! population size and an evaluation mode.

use super::{CmaEs, LShade, Sabo, Sca, Sfo};
use crate::{EvalMode, OptError, Optimizer};
use std::fmt;
use std::str::FromStr;

/// An algorithm of the toolkit, by name.
///
/// Parsing is case-insensitive: `misabo`, `sabo`, `sabo-v2` (SABO + Sobol),
/// `sabo-v3` (SABO + Sobol + LensOBL), the paper's ablation aliases `v1`
/// (= `sabo`), `v2`, `v3`, `v4` (= `misabo`), `sca`, `sfo`, `cmaes`
/// (also `cma-es`), `lshade` (also `l-shade`). [`fmt::Display`] writes the
/// canonical name, which parses back to the same value.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "kebab-case")]
pub enum AlgoSpec {
    /// MISABO: SABO + Sobol + LensOBL + DLH (ablation V4).
    Misabo,
    /// SABO as released by its authors (ablation V1).
    Sabo,
    /// SABO + Sobol initialisation (ablation V2).
    SaboV2,
    /// SABO + Sobol + LensOBL (ablation V3).
    SaboV3,
    /// Sine Cosine Algorithm (Mirjalili 2016).
    Sca,
    /// Sailfish Optimizer (Shadravan et al. 2019).
    Sfo,
    /// CMA-ES (Hansen).
    CmaEs,
    /// L-SHADE (Tanabe & Fukunaga 2014).
    LShade,
}

impl AlgoSpec {
    /// The four algorithms of the paper's Table 2, in its column order.
    pub const ALL_PAPER: [AlgoSpec; 4] = [
        AlgoSpec::Misabo,
        AlgoSpec::Sabo,
        AlgoSpec::Sca,
        AlgoSpec::Sfo,
    ];

    /// The ablation configurations V1..V4 of the paper's Table 6.
    pub const ABLATION: [AlgoSpec; 4] = [
        AlgoSpec::Sabo,
        AlgoSpec::SaboV2,
        AlgoSpec::SaboV3,
        AlgoSpec::Misabo,
    ];

    /// Every algorithm.
    pub const ALL: [AlgoSpec; 8] = [
        AlgoSpec::Misabo,
        AlgoSpec::Sabo,
        AlgoSpec::SaboV2,
        AlgoSpec::SaboV3,
        AlgoSpec::Sca,
        AlgoSpec::Sfo,
        AlgoSpec::CmaEs,
        AlgoSpec::LShade,
    ];

    /// Revision of the algorithm's runs: raised whenever the same seed stops
    /// giving the same run (SCA: 2 since its `sin`/`cos` became
    /// [`crate::trig`]'s; every other algorithm: 1).
    pub fn revision(&self) -> u32 {
        match self {
            AlgoSpec::Sca => 2,
            _ => 1,
        }
    }

    /// The algorithm's part of a stored run's key: [`AlgoSpec::cli_name`],
    /// with `@r<revision>` appended from revision 2 on, so that runs of an
    /// older revision are never reused and those of unchanged algorithms
    /// still are.
    pub fn run_key(&self) -> String {
        match self.revision() {
            1 => self.cli_name().to_string(),
            r => format!("{}@r{r}", self.cli_name()),
        }
    }

    /// Canonical command-line name (what [`fmt::Display`] writes).
    pub fn cli_name(&self) -> &'static str {
        match self {
            AlgoSpec::Misabo => "misabo",
            AlgoSpec::Sabo => "sabo",
            AlgoSpec::SaboV2 => "sabo-v2",
            AlgoSpec::SaboV3 => "sabo-v3",
            AlgoSpec::Sca => "sca",
            AlgoSpec::Sfo => "sfo",
            AlgoSpec::CmaEs => "cmaes",
            AlgoSpec::LShade => "lshade",
        }
    }

    /// Label for tables and figures (the built optimizer's
    /// [`Optimizer::name`] in its default configuration).
    pub fn label(&self) -> &'static str {
        match self {
            AlgoSpec::Misabo => "MISABO",
            AlgoSpec::Sabo => "SABO",
            AlgoSpec::SaboV2 => "SABO+Sobol",
            AlgoSpec::SaboV3 => "SABO+Sobol+LensOBL",
            AlgoSpec::Sca => "SCA",
            AlgoSpec::Sfo => "SFO",
            AlgoSpec::CmaEs => "CMA-ES",
            AlgoSpec::LShade => "L-SHADE",
        }
    }

    /// The SABO configuration of this spec, if it is one of the SABO family.
    pub fn sabo_config(&self, pop: usize) -> Option<Sabo> {
        match self {
            AlgoSpec::Misabo => Some(Sabo::misabo(pop)),
            AlgoSpec::Sabo => Some(Sabo::sabo(pop)),
            AlgoSpec::SaboV2 => Some(Sabo::v2(pop)),
            AlgoSpec::SaboV3 => Some(Sabo::v3(pop)),
            _ => None,
        }
    }

    /// Build the optimizer with population `pop` (for CMA-ES λ and for
    /// L-SHADE the initial NP, 0 = their default) and evaluation `mode`.
    ///
    /// # Errors
    /// The optimizer's own parameter validation
    /// ([`OptError::PopulationTooSmall`], [`OptError::InvalidParameter`]).
    pub fn build(
        &self,
        pop: usize,
        mode: EvalMode,
    ) -> Result<Box<dyn Optimizer + Send + Sync>, OptError> {
        let opt: Box<dyn Optimizer + Send + Sync> = match self {
            AlgoSpec::Misabo | AlgoSpec::Sabo | AlgoSpec::SaboV2 | AlgoSpec::SaboV3 => Box::new(
                self.sabo_config(pop)
                    .expect("SABO family has a SABO configuration")
                    .mode(mode),
            ),
            AlgoSpec::Sca => Box::new(Sca::new(pop).mode(mode)),
            AlgoSpec::Sfo => Box::new(Sfo::new(pop).mode(mode)),
            AlgoSpec::CmaEs => Box::new(CmaEs::with_population(pop).mode(mode)),
            AlgoSpec::LShade => Box::new(LShade::with_population(pop).mode(mode)),
        };
        opt.validate()?;
        Ok(opt)
    }
}

impl fmt::Display for AlgoSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.cli_name())
    }
}

/// An unknown algorithm name.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "unknown algorithm `{0}`: expected one of misabo, sabo, sabo-v2, sabo-v3, v1, v2, v3, v4, sca, sfo, cmaes, lshade"
)]
pub struct UnknownAlgo(pub String);

impl FromStr for AlgoSpec {
    type Err = UnknownAlgo;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let lower = s.trim().to_ascii_lowercase();
        Ok(match lower.as_str() {
            "misabo" | "v4" => AlgoSpec::Misabo,
            "sabo" | "v1" => AlgoSpec::Sabo,
            "sabo-v2" | "v2" => AlgoSpec::SaboV2,
            "sabo-v3" | "v3" => AlgoSpec::SaboV3,
            "sca" => AlgoSpec::Sca,
            "sfo" => AlgoSpec::Sfo,
            "cmaes" | "cma-es" => AlgoSpec::CmaEs,
            "lshade" | "l-shade" => AlgoSpec::LShade,
            _ => return Err(UnknownAlgo(s.to_string())),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for a in AlgoSpec::ALL {
            assert_eq!(a.to_string().parse::<AlgoSpec>().unwrap(), a);
            assert_eq!(a.cli_name().to_uppercase().parse::<AlgoSpec>().unwrap(), a);
        }
        assert_eq!("V1".parse::<AlgoSpec>().unwrap(), AlgoSpec::Sabo);
        assert_eq!("v4".parse::<AlgoSpec>().unwrap(), AlgoSpec::Misabo);
        assert!("pso".parse::<AlgoSpec>().is_err());
    }

    #[test]
    fn sabo_family_labels_match_names() {
        for a in AlgoSpec::ABLATION
            .into_iter()
            .chain([AlgoSpec::Sca, AlgoSpec::Sfo])
        {
            let opt = a.build(10, EvalMode::Faithful).unwrap();
            assert_eq!(opt.name(), a.label());
        }
    }
}
