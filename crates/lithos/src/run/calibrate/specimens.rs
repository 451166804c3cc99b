//! The calibration's specimens: from a file, or generated once per seed and reused by every
//! run of that seed (the Brazilian disc cut from the same growth where it can be).

use super::*;

/// The case's specimen sections with their keys.
pub(super) fn specimen_sections(
    c: &CalibrationSection,
) -> Vec<(&'static str, &CalibrationSpecimen)> {
    let mut v = vec![("calibration.ucs_specimen", &c.ucs_specimen)];
    if let Some(b) = &c.brazilian_specimen {
        v.push(("calibration.brazilian_specimen", b));
    }
    v
}

/// A specimen's source: a file (with its density) or a generation spec, checked.
#[derive(Debug)]
pub(super) enum Source {
    File(PathBuf, f64),
    Generate(crate::specimen::generate::SpecimenSpec),
}

pub(super) fn specimen_source<D: Dim>(
    cf: &CaseFile,
    key: &str,
    s: &CalibrationSpecimen,
) -> Result<Source, CaseError> {
    match (&s.file, &s.generate) {
        (Some(f), None) => {
            let density = s.density.ok_or_else(|| {
                cf.err(
                    &format!("{key}.density"),
                    "is required with `file` (kg/m^3)",
                )
            })?;
            let path = cf.dir.join(f);
            if !path.is_file() {
                return Err(cf.err(
                    &format!("{key}.file"),
                    format!("is \"{f}\": no such file ({})", path.display()),
                ));
            }
            Ok(Source::File(
                std::path::absolute(&path).unwrap_or(path),
                density.get(),
            ))
        }
        (None, Some(g)) => {
            if s.density.is_some() {
                return Err(cf.err(
                    &format!("{key}.density"),
                    "goes in the generation's own section (`generate.density`)",
                ));
            }
            // the generator's checks name `specimen.*`: put them under this section's key
            crate::run::build::specimen_spec::<D>(cf, g, g.density.get())
                .map(Source::Generate)
                .map_err(|e| {
                    let m = e.message.clone();
                    match m.strip_prefix("`specimen.") {
                        Some(rest) => match rest.split_once("`: ") {
                            Some((k, why)) => cf.err(&format!("{key}.generate.{k}"), why),
                            None => e,
                        },
                        None => e,
                    }
                })
        }
        _ => Err(cf.err(
            key,
            "give either `file` (with `density`) or a `generate` section, not both or neither",
        )),
    }
}

impl Calibration<'_> {
    /// Generates (or takes from the case) each test's specimen for `seeds`, in parallel over
    /// the seeds. A Brazilian disc whose generation differs from the UCS specimen's box in its
    /// shape only is cut from that seed's box packing (`specimen::generate::cut`: the same
    /// particles as its own generation, to the bit, for no second growth).
    pub(super) fn make_specimens<D: Dim>(&self, seeds: &[u64]) -> Result<(), RunError> {
        use crate::specimen::generate::{cut, generate, SpecimenShape};
        let sections = specimen_sections(self.c);
        let sources: Vec<Source> = sections
            .iter()
            .map(|(key, s)| specimen_source::<D>(self.cf, key, s))
            .collect::<Result<_, _>>()?;
        let shared = match (&sources[0], sources.get(1)) {
            (Source::Generate(a), Some(Source::Generate(b))) => {
                let boxed = |s: &crate::specimen::generate::SpecimenSpec| {
                    let mut s = s.clone();
                    s.shape = SpecimenShape::Box;
                    format!("{s:?}")
                };
                matches!(a.shape, SpecimenShape::Box) && boxed(a) == boxed(b)
            }
            _ => false,
        };
        let dir = self.out.join("specimens");
        let path = |t: Test, seed: u64| {
            let name = match t {
                Test::Ucs => "ucs",
                Test::Brazilian => "disc",
            };
            dir.join(format!("{name}_seed{seed}.xyzr"))
        };
        let written =
            |t: Test, seed: u64, w: &crate::world::World<D>| -> Result<PathBuf, RunError> {
                std::fs::create_dir_all(&dir)?;
                let p = path(t, seed);
                crate::io::write_xyzr(w, &p)?;
                self.done.fetch_add(1, Ordering::Relaxed);
                self.tick();
                Ok(p)
            };
        // what the files were generated from: a resumed calibration reuses a seed's files
        // (written atomically: whole, or not there) only where it is the same
        let stamp = format!("{sources:?}\n");
        let stamp_path = dir.join("sources.txt");
        let reuse =
            self.opts.resume && std::fs::read_to_string(&stamp_path).is_ok_and(|s| s == stamp);
        let results: Vec<Result<Vec<Made>, RunError>> = seeds
            .par_iter()
            .map(|&seed| {
                let mut made = vec![];
                let tests = self.tests();
                let generated = |t: &Test| matches!(sources[*t as usize], Source::Generate(_));
                if reuse
                    && tests
                        .iter()
                        .filter(|t| generated(t))
                        .all(|&t| path(t, seed).is_file())
                {
                    for (&t, src) in tests.iter().zip(&sources) {
                        self.done.fetch_add(1, Ordering::Relaxed);
                        made.push(match src {
                            Source::File(p, density) => ((t, seed), p.clone(), *density),
                            Source::Generate(spec) => ((t, seed), path(t, seed), spec.density),
                        });
                    }
                    return Ok(made);
                }
                let mut packing = None;
                for (k, (t, src)) in self.tests().into_iter().zip(&sources).enumerate() {
                    match src {
                        Source::File(p, density) => {
                            self.done.fetch_add(1, Ordering::Relaxed);
                            made.push(((t, seed), p.clone(), *density));
                        }
                        Source::Generate(spec) => {
                            let mut spec = spec.clone();
                            spec.seed = seed;
                            let key = sections[k].0;
                            let failed = |e| self.cf.err(&format!("{key}.generate"), e);
                            let w = match (&packing, shared && t == Test::Brazilian) {
                                (Some(boxed), true) => cut(&spec, boxed).map_err(failed)?,
                                _ => generate::<D>(&spec).map_err(failed)?.0,
                            };
                            made.push(((t, seed), written(t, seed, &w)?, spec.density));
                            packing = Some(w);
                        }
                    }
                }
                Ok(made)
            })
            .collect();
        if sources.iter().any(|s| matches!(s, Source::Generate(_))) {
            std::fs::create_dir_all(&dir)?;
            crate::io::atomic_write(&stamp_path, stamp.as_bytes())?;
        }
        let mut map = self.specimens.lock().unwrap_or_else(|e| e.into_inner());
        for r in results {
            for (k, p, density) in r? {
                map.insert(k, (p, density));
            }
        }
        Ok(())
    }

    /// The particle file and density of test `t`'s specimen of `seed`.
    pub(super) fn specimen(&self, t: Test, seed: u64) -> Option<(PathBuf, f64)> {
        self.specimens
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .get(&(t, seed))
            .cloned()
    }

    /// The world of the UCS test of `micro` on the first sweep seed's specimen, as its run
    /// builds it (the particle file read by the case's own reader, the bonds made): the
    /// reference for the elastic runs' speed and for the mean radius of eq. (59).
    pub(super) fn reference_world<D: Dim>(
        &self,
        micro: Micro,
    ) -> Result<crate::world::World<D>, RunError> {
        let seed = self.sweep_seeds()[0];
        let (path, density) = self
            .specimen(Test::Ucs, seed)
            .ok_or_else(|| RunError::Output("no UCS specimen".into()))?;
        let p = Point {
            name: "reference".into(),
            test: Test::Ucs,
            micro,
            seed,
            loading: Loading::Full,
        };
        let text = self.case_text(&p, &path.to_string_lossy(), density, false);
        let cf = CaseFile::parse(&text, "reference.toml", &self.out)?;
        Ok(crate::run::build::build_world::<D>(&cf)?.0)
    }
}

/// The mean radius of an `x y z r [fixed]` particle file (`io::xyzr_rows`).
pub(super) fn mean_radius(path: &std::path::Path) -> Result<f64, RunError> {
    let text = std::fs::read_to_string(path)?;
    let (mut sum, mut n) = (0.0, 0usize);
    for (ln, row) in crate::io::xyzr_rows(&text) {
        let row = row.map_err(|line| {
            RunError::Output(format!(
                "{}:{}: expected `x y z r [fixed]`, found \"{line}\"",
                path.display(),
                ln + 1
            ))
        })?;
        sum += row[3];
        n += 1;
    }
    if n == 0 {
        return Err(RunError::Output(format!(
            "{}: no particles",
            path.display()
        )));
    }
    Ok(sum / n as f64)
}
