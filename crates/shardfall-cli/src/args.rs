//! Value parsers shared by the subcommands.

use clap::ValueEnum;
use glam::DVec3;
use shardfall::pattern::{Material, SitePacking};

/// Parses `X,Y,Z` (three finite numbers, negative allowed: `-3,0,2`).
pub fn vec3(s: &str) -> Result<DVec3, String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    let bad = || format!("expected X,Y,Z (three finite numbers separated by commas), got '{s}'");
    if parts.len() != 3 {
        return Err(bad());
    }
    let mut v = [0.0; 3];
    for (slot, part) in v.iter_mut().zip(&parts) {
        *slot = part.parse::<f64>().map_err(|_| bad())?;
        if !slot.is_finite() {
            return Err(bad());
        }
    }
    Ok(DVec3::from_array(v))
}

/// Parses a positive, finite number.
pub fn positive(s: &str) -> Result<f64, String> {
    let x: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("'{s}' is not a number"))?;
    if x.is_finite() && x > 0.0 {
        Ok(x)
    } else {
        Err(format!("must be positive and finite, got {s}"))
    }
}

/// Parses a cell count (at least 1; the upper limit is the pattern generator's).
pub fn cells(s: &str) -> Result<usize, String> {
    let n: usize = s
        .trim()
        .parse()
        .map_err(|_| format!("'{s}' is not a whole number of cells"))?;
    if n == 0 {
        Err("a pattern needs at least 1 cell, got 0".to_string())
    } else {
        Ok(n)
    }
}

/// Destruction material on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum MaterialArg {
    /// Rock-like pieces from a 3D Voronoi diagram.
    Concrete,
    /// Splinters: 2D Voronoi columns along the grain, split in three.
    Wood,
}

impl From<MaterialArg> for Material {
    fn from(m: MaterialArg) -> Material {
        match m {
            MaterialArg::Concrete => Material::Concrete,
            MaterialArg::Wood => Material::Wood,
        }
    }
}

/// How concrete sites are spread in the blast sphere.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum, Default)]
pub enum PackingArg {
    /// Uniform density.
    #[default]
    Uniform,
    /// Denser towards the centre (strength 1): smaller pieces near the impact.
    Centered,
}

impl From<PackingArg> for SitePacking {
    fn from(p: PackingArg) -> SitePacking {
        match p {
            PackingArg::Uniform => SitePacking::Uniform,
            PackingArg::Centered => SitePacking::Centered { strength: 1.0 },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vec3_takes_negatives_and_rejects_junk() {
        assert_eq!(vec3("-3,0,2.5").unwrap(), DVec3::new(-3.0, 0.0, 2.5));
        assert_eq!(vec3(" 1 , -2e3 ,0").unwrap(), DVec3::new(1.0, -2000.0, 0.0));
        for bad in ["1,2", "1,2,3,4", "a,b,c", "nan,0,0", "inf,0,0", ""] {
            assert!(vec3(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn positive_and_cells() {
        assert_eq!(positive("0.5").unwrap(), 0.5);
        for bad in ["0", "-1", "nan", "inf", "x"] {
            assert!(positive(bad).is_err(), "{bad}");
        }
        assert_eq!(cells("64").unwrap(), 64);
        assert!(cells("0").is_err());
        assert!(cells("-3").is_err());
    }
}
