//! Projected coordinates (e.g. UTM, `EPSG:32610`) to WGS84 latitude and
//! longitude, through PROJ, for tracks exported in a map projection
//! (`--track-crs`).
//!
//! Only this conversion needs PROJ: the rest of rangefit's geodesy is the
//! closed-form WGS84 algebra of the parent module. PROJ picks the datum
//! transformation to WGS84 itself (`proj_create_crs_to_crs`); for a NAD83
//! based CRS with no grid installed that is a ballpark (≈1 m) shift, which is
//! why a WGS84-based CRS (UTM `EPSG:326xx`/`327xx`) is the one to use when
//! there is a choice.
//!
//! ```
//! use rangefit::geodesy::projected::ProjectedCrs;
//! let utm10n = ProjectedCrs::new("EPSG:32610")?;
//! let p = utm10n.to_geodetic(589_325.7116, 4_062_059.1216)?;
//! assert!((p.lat_deg - 36.7).abs() < 1e-8 && (p.lon_deg + 122.0).abs() < 1e-8);
//! # Ok::<(), rangefit::Error>(())
//! ```

use super::Geodetic;
use crate::error::{Error, Result};

/// A projected CRS and PROJ's transformation from it to WGS84 geographic.
pub struct ProjectedCrs {
    /// The CRS as the user named it, for messages.
    name: String,
    to_wgs84: proj::Proj,
}

impl std::fmt::Debug for ProjectedCrs {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ProjectedCrs")
            .field("name", &self.name)
            .finish()
    }
}

impl ProjectedCrs {
    /// The transformation from `crs` (anything PROJ accepts: `EPSG:32610`,
    /// a PROJ string, WKT) to WGS84 latitude/longitude.
    ///
    /// Fails with [`Error::Usage`] when PROJ does not know the CRS, or when it
    /// is not a projected CRS: easting and northing in metres would otherwise
    /// be silently read as degrees.
    pub fn new(crs: &str) -> Result<Self> {
        let definition = proj::Proj::new(crs).map_err(|e| {
            Error::Usage(format!("--track-crs {crs:?}: PROJ does not know it: {e}"))
        })?;
        let wkt = definition
            .as_wkt(None, None)
            .map_err(|e| Error::Usage(format!("--track-crs {crs:?}: cannot describe it: {e}")))?;
        // WKT2 names a projected CRS PROJCRS (WKT1: PROJCS); a compound CRS
        // (COMPOUNDCRS) may hold one, e.g. UTM + a vertical datum.
        let head = wkt.trim_start();
        let projected = head.starts_with("PROJCRS")
            || head.starts_with("PROJCS")
            || (head.starts_with("COMPOUNDCRS") && head.contains("PROJCRS"));
        if !projected {
            let kind: String = head
                .chars()
                .take_while(|c| c.is_ascii_alphanumeric())
                .collect();
            return Err(Error::Usage(format!(
                "--track-crs {crs:?} is not a projected CRS (PROJ describes it as {kind}); \
                 give a map projection such as EPSG:32610, or omit --track-crs for latitude/longitude"
            )));
        }
        // The crate normalises axis order to (easting, northing) in and
        // (longitude, latitude) out, whatever the CRS definitions say.
        let to_wgs84 = proj::Proj::new_known_crs(crs, "EPSG:4326", None).map_err(|e| {
            Error::Usage(format!(
                "--track-crs {crs:?}: no transformation to WGS84: {e}"
            ))
        })?;
        Ok(ProjectedCrs {
            name: crs.to_string(),
            to_wgs84,
        })
    }

    /// The CRS as given to [`ProjectedCrs::new`].
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Latitude and longitude (degrees, WGS84) of an easting and northing in
    /// the CRS's units (metres for UTM). The height is left at 0: a projected
    /// CRS carries none, the track's own height column stays authoritative.
    ///
    /// Fails with [`Error::Usage`] naming the CRS when PROJ cannot invert the
    /// point (far outside the projection's domain); callers turn it into an
    /// input error at the row.
    pub fn to_geodetic(&self, easting_m: f64, northing_m: f64) -> Result<Geodetic> {
        if !easting_m.is_finite() || !northing_m.is_finite() {
            return Err(Error::Usage(format!(
                "{}: non-finite coordinates ({easting_m}, {northing_m})",
                self.name
            )));
        }
        let (lon_deg, lat_deg) = self
            .to_wgs84
            .convert((easting_m, northing_m))
            .map_err(|e| {
                Error::Usage(format!(
                    "{}: cannot convert ({easting_m}, {northing_m}): {e}",
                    self.name
                ))
            })?;
        if !lat_deg.is_finite() || !lon_deg.is_finite() || lat_deg.abs() > 90.0 {
            return Err(Error::Usage(format!(
                "{}: ({easting_m}, {northing_m}) is outside the projection",
                self.name
            )));
        }
        Ok(Geodetic::new(lat_deg, lon_deg, 0.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn geographic_crs_is_refused() {
        let e = ProjectedCrs::new("EPSG:4326").unwrap_err();
        assert!(e.to_string().contains("not a projected CRS"), "{e}");
    }

    #[test]
    fn unknown_crs_is_refused() {
        let e = ProjectedCrs::new("EPSG:999999").unwrap_err();
        assert!(matches!(e, Error::Usage(_)), "{e}");
    }
}
