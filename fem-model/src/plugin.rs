//! How a domain plugin (a domain model built on the framework) extends the generic layer.
//!
//! A plugin adds
//! - **sections** to the model file ([`Sections`]): top-level fields parsed with the file, merged
//!   under `extends`, dropped from included models, and attached to the validated
//!   [`Model`] as the plugin's own data ([`Plugin::attach`]);
//! - **study items** ([`Variants`]): outputs, feasibility rules and figures that a study file
//!   names like the generic ones, evaluated by the plugin's [`StudyExtension`];
//! - **report lines** of `solve` and the probes of `transient` and `modal`.
//!
//! [`NoPlugin`] is the plain framework: the `fem` command. The generic layer never names a
//! plugin; a model without the plugin's sections is an ordinary model.

use std::fmt::Debug;
use std::marker::PhantomData;

use serde::de::{EnumAccess, Error as _, MapAccess, VariantAccess, Visitor};
use serde::{Deserialize, Deserializer};

use crate::error::ModelError;
use crate::model::{Instance, Model, Solution};
use crate::study::{Study, StudyResults};

/// Top-level model-file fields of a plugin.
pub trait Sections: Default + Clone + Debug + PartialEq + Send + Sync + 'static {
    /// The field names, as written in the file.
    const FIELDS: &'static [&'static str];

    /// Reads the value of field `field` (one of [`Sections::FIELDS`]) from `map`.
    fn deserialize_field<'de, A: MapAccess<'de>>(&mut self, field: &str, map: &mut A) -> Result<(), A::Error>;

    /// Merges the sections of a file that `extends` this one: what `child` gives replaces or
    /// adds to what is inherited, like every other section.
    fn extend(&mut self, child: Self);

    /// Renames node references when the model is included with a prefix (see
    /// [`crate::compose`]). An included model's sections are then dropped unless
    /// [`Sections::keep_when_included`] says otherwise.
    fn rename_nodes(&mut self, rename: &dyn Fn(&str) -> String);

    /// Whether an included model keeps these sections (default: no, they belong to it).
    fn keep_when_included(&self) -> bool {
        false
    }
}

/// No plugin sections.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct NoSections;

impl Sections for NoSections {
    const FIELDS: &'static [&'static str] = &[];
    fn deserialize_field<'de, A: MapAccess<'de>>(&mut self, field: &str, _: &mut A) -> Result<(), A::Error> {
        Err(A::Error::custom(format!("unknown field `{field}`")))
    }
    fn extend(&mut self, _: Self) {}
    fn rename_nodes(&mut self, _: &dyn Fn(&str) -> String) {}
}

/// An enum of study items (outputs, rules or figures) whose variants a study file names next
/// to the generic ones, e.g. `R(name: "r_rs", at: Param("x_rs"))`.
pub trait Variants: Sized + Clone + Debug + Send + Sync + 'static {
    /// The variant names.
    const NAMES: &'static [&'static str];

    /// Reads variant `name` (one of [`Variants::NAMES`]) from `variant`.
    fn deserialize_variant<'de, V: VariantAccess<'de>>(name: &str, variant: V) -> Result<Self, V::Error>;
}

/// The empty set of variants (a plugin without study items).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NoVariants {}

impl Variants for NoVariants {
    const NAMES: &'static [&'static str] = &[];
    fn deserialize_variant<'de, V: VariantAccess<'de>>(name: &str, _: V) -> Result<Self, V::Error> {
        Err(V::Error::custom(format!("unknown variant `{name}`")))
    }
}

/// Reads a struct variant `Name(field: ..., ...)` into `T` (a struct with the variant's fields,
/// deserialized with `deny_unknown_fields`, so that a misspelt field is located).
pub fn struct_variant<'de, T: Deserialize<'de>, V: VariantAccess<'de>>(variant: V) -> Result<T, V::Error> {
    struct Fields<T>(PhantomData<T>);
    impl<'de, T: Deserialize<'de>> Visitor<'de> for Fields<T> {
        type Value = T;
        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            f.write_str("named fields, e.g. (name: \"x\", ...)")
        }
        fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<T, A::Error> {
            T::deserialize(serde::de::value::MapAccessDeserializer::new(map))
        }
    }
    variant.struct_variant(&[], Fields(PhantomData))
}

/// A variant's name, read as an identifier (RON writes `R(...)`, not `"R"(...)`).
struct VariantName(String);

impl<'de> Deserialize<'de> for VariantName {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Name;
        impl Visitor<'_> for Name {
            type Value = VariantName;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a variant name")
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<VariantName, E> {
                Ok(VariantName(v.to_string()))
            }
        }
        d.deserialize_identifier(Name)
    }
}

/// A study item: one of the generic variants `G` or one of the plugin's `P`.
#[derive(Debug, Clone)]
pub enum Item<G, P> {
    /// A generic item.
    Generic(G),
    /// A plugin item.
    Plugin(P),
}

impl<'de, G: Variants, P: Variants> Deserialize<'de> for Item<G, P> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct ItemVisitor<G, P>(PhantomData<(G, P)>);
        impl<'de, G: Variants, P: Variants> Visitor<'de> for ItemVisitor<G, P> {
            type Value = Item<G, P>;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                write!(f, "one of {}", G::NAMES.iter().chain(P::NAMES).copied().collect::<Vec<_>>().join(", "))
            }
            fn visit_enum<A: EnumAccess<'de>>(self, data: A) -> Result<Self::Value, A::Error> {
                let (VariantName(name), variant) = data.variant()?;
                if G::NAMES.contains(&name.as_str()) {
                    G::deserialize_variant(&name, variant).map(Item::Generic)
                } else if P::NAMES.contains(&name.as_str()) {
                    P::deserialize_variant(&name, variant).map(Item::Plugin)
                } else {
                    let known: Vec<&str> = G::NAMES.iter().chain(P::NAMES).copied().collect();
                    Err(A::Error::custom(format!("unknown variant `{name}`; expected one of {}", known.join(", "))))
                }
            }
        }
        d.deserialize_enum("Item", &[], ItemVisitor(PhantomData))
    }
}

/// What a plugin adds to a `solve` report.
#[derive(Debug, Clone, Default)]
pub struct SolveExtras {
    /// Lines appended to the readable summary.
    pub text: String,
    /// Fields added to the top level of the `--json` object (SI units).
    pub json: serde_json::Map<String, serde_json::Value>,
    /// Files written into `--out`: (file name, bytes).
    pub files: Vec<(String, Vec<u8>)>,
    /// Figures written into `--out` as SVG and PNG: (file stem, figure).
    pub figures: Vec<(String, crate::plot::LineFigure)>,
}

/// What a probe adds to a transient run's outputs.
#[derive(Debug, Clone, Default)]
pub struct ProbeReport {
    /// Lines appended to the readable summary.
    pub text: String,
    /// Files written into `--out`: (file name, bytes).
    pub files: Vec<(String, Vec<u8>)>,
    /// Line figures written into `--out`: (file stem, figure).
    pub lines: Vec<(String, crate::plot::LineFigure)>,
    /// Heat maps written into `--out`: (file stem, figure).
    pub maps: Vec<(String, crate::heatmap::HeatMap)>,
}

/// A scalar a plugin computes from any displacement vector of a model, recorded at every
/// step of a transient run (e.g. a relative displacement at a landmark).
pub trait Probe {
    /// Name: the JSON key and the CSV column stem (e.g. `r_rs`).
    fn name(&self) -> &str;
    /// SI unit of the value.
    fn unit(&self) -> &str;
    /// The value for displacements `u` (equation order, SI).
    fn value(&self, u: &[f64]) -> f64;
    /// Figures, files and summary lines of a run; `series` is the value at every step and
    /// `static_value` its value in the static solution at the held loads.
    fn report(
        &self,
        model: &Model,
        result: &crate::dynamics::TransientResult,
        series: &[f64],
        static_value: f64,
    ) -> ProbeReport;
}

/// How the generic `modal` figure draws a model: the nodes along which mode shapes are
/// plotted, and named positions to mark (in m).
#[derive(Debug, Clone, Default)]
pub struct ModalView {
    /// Nodes in plotting order.
    pub nodes: Vec<fem_core::NodeId>,
    /// Marked positions (name, x in m).
    pub markers: Vec<(String, f64)>,
    /// Axis label of the position axis.
    pub x_label: String,
}

/// A plugin: its model-file sections, its study items and its report hooks.
pub trait Plugin: Sized + Send + Sync + 'static {
    /// The command name, for messages (`fem` for the plain framework).
    const COMMAND: &'static str;
    /// Model-file sections.
    type Sections: Sections;
    /// Study outputs.
    type Output: Variants;
    /// Feasibility rules.
    type Rule: Variants;
    /// Study figures.
    type Figure: Variants;
    /// The plugin's state of one study.
    type Study: StudyExtension<Self>;

    /// Resolves the sections against the validated model and stores the result in it
    /// ([`Model::set_extension`]); errors name the section and field.
    fn attach(sections: Self::Sections, model: &mut Model) -> Result<(), ModelError>;

    /// What the plugin adds to a static solve's report.
    fn solve_extras(_model: &Model, _solution: &Solution) -> Result<SolveExtras, ModelError> {
        Ok(SolveExtras::default())
    }

    /// A probe for transient runs, if the model has the plugin's sections.
    fn probe(_model: &Model, _instance: &Instance) -> Result<Option<Box<dyn Probe>>, ModelError> {
        Ok(None)
    }

    /// The model `explore` opens when none is named (a path relative to the working folder).
    const DEFAULT_MODEL: Option<&'static str> = None;

    /// How `modal` draws the model (None: every node with transverse DOFs, by x).
    fn modal_view(_model: &Model, _instance: &Instance) -> Option<ModalView> {
        None
    }

    /// The column (name, SI unit) of a plugin output that is a number per point; None for
    /// outputs that are not columns (a shape class, sampled profiles).
    fn output_column(_output: &Self::Output) -> Option<(String, String)> {
        None
    }

    /// The plugin's part of a study: its outputs (with their column index among all outputs,
    /// for outputs that are columns; `usize::MAX` for the others),
    /// rules and figures, resolved against `study` (whose generic parts are ready).
    fn study(
        study: &Study<Self>,
        outputs: Vec<(usize, Self::Output)>,
        rules: Vec<Self::Rule>,
        figures: Vec<Self::Figure>,
    ) -> Result<Self::Study, ModelError>;
}

/// A plugin's per-study state: evaluates its outputs and rules at each point and draws its
/// figures.
pub trait StudyExtension<P: Plugin>: Debug + Clone + Send + Sync {
    /// What the plugin records at a point besides numeric outputs (e.g. a shape class).
    type Point: Debug + Clone + PartialEq + Send + Sync;
    /// One thread's reusable buffers.
    type Worker: Clone + Send + Sync;

    /// A fresh worker.
    fn worker(&self) -> Self::Worker;
    /// Evaluates the plugin's outputs at a solved point, writing each into `outputs` at its
    /// column index, and returns its point record and whether its rules hold.
    fn evaluate(
        &self,
        worker: &mut Self::Worker,
        study: &Study<P>,
        values: &[f64],
        solution: &Solution,
        outputs: &mut [f64],
    ) -> Result<(Self::Point, bool), ModelError>;
    /// Extra `results.csv` columns after the outputs (header names).
    fn csv_header(&self) -> Vec<String> {
        Vec::new()
    }
    /// The extra fields of one row, each preceded by a comma.
    fn csv_fields(&self, _point: &Self::Point, _out: &mut Vec<u8>) {}
    /// The types of the extra columns in `results.parquet` (default: all text).
    fn column_types(&self) -> Vec<crate::study::ColumnType> {
        vec![crate::study::ColumnType::Text; self.csv_header().len()]
    }
    /// The extra fields of one row, typed as [`Self::column_types`] says (default: the CSV
    /// fields, as text).
    fn fields(&self, point: &Self::Point, out: &mut Vec<crate::study::Field>) {
        let mut bytes = Vec::new();
        self.csv_fields(point, &mut bytes);
        let text = String::from_utf8_lossy(&bytes);
        out.extend(text.split(',').skip(1).map(|f| crate::study::Field::Text(f.to_string().into())));
    }
    /// Extra files of a run (e.g. sampled profiles): (file name, bytes).
    fn files(&self, _results: &StudyResults<'_, P>) -> Vec<(String, Vec<u8>)> {
        Vec::new()
    }
    /// Draws the plugin's figures into `dir`, returning the files written.
    fn draw(
        &self,
        _results: &StudyResults<'_, P>,
        _dir: &std::path::Path,
    ) -> Result<Vec<std::path::PathBuf>, ModelError> {
        Ok(Vec::new())
    }
    /// Whether the study has any rule (so `results.csv` gets a `feasible` column).
    fn has_rules(&self) -> bool {
        false
    }
    /// Each of the plugin's rules at a point, as (readable rule, holds), for the explorer
    /// (`explore --study`); empty if the plugin has no rules.
    fn rule_verdicts(&self, _study: &Study<P>, _point: &Self::Point) -> Vec<(String, bool)> {
        Vec::new()
    }
    /// Whether [`StudyExtension::files`] or [`StudyExtension::draw`] writes anything, so that
    /// a run must keep every point's results in memory (otherwise it only streams its rows).
    fn needs_results(&self) -> bool {
        false
    }
    /// Bytes of heap memory each kept point's record holds (e.g. a sampled profile), for the
    /// memory budget of runs that keep every point ([`crate::cli::study::MAX_KEPT_BYTES`]).
    fn kept_bytes_per_point(&self) -> usize {
        0
    }
}

/// The plain framework: no sections, no plugin study items.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoPlugin;

/// The study state of [`NoPlugin`]: nothing.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoStudy;

impl StudyExtension<NoPlugin> for NoStudy {
    type Point = ();
    type Worker = ();
    fn worker(&self) {}
    fn evaluate(
        &self,
        _: &mut (),
        _: &Study<NoPlugin>,
        _: &[f64],
        _: &Solution,
        _: &mut [f64],
    ) -> Result<((), bool), ModelError> {
        Ok(((), true))
    }
}

impl Plugin for NoPlugin {
    const COMMAND: &'static str = "fem";
    type Sections = NoSections;
    type Output = NoVariants;
    type Rule = NoVariants;
    type Figure = NoVariants;
    type Study = NoStudy;
    fn attach(_: NoSections, _: &mut Model) -> Result<(), ModelError> {
        Ok(())
    }
    fn study(
        _: &Study<Self>,
        _: Vec<(usize, NoVariants)>,
        _: Vec<NoVariants>,
        _: Vec<NoVariants>,
    ) -> Result<NoStudy, ModelError> {
        Ok(NoStudy)
    }
}

/// Reads variant `name` of a `#[derive(Deserialize)]` enum `T` from `variant`: the bridge that
/// lets a plugin declare its study items as an ordinary serde enum.
pub fn derived_variant<'de, T: Deserialize<'de>, V: VariantAccess<'de>>(name: &str, variant: V) -> Result<T, V::Error> {
    struct Rewrap<V> {
        name: String,
        variant: V,
    }
    impl<'de, A: VariantAccess<'de>> EnumAccess<'de> for Rewrap<A> {
        type Error = A::Error;
        type Variant = A;
        fn variant_seed<S: serde::de::DeserializeSeed<'de>>(self, seed: S) -> Result<(S::Value, A), A::Error> {
            let value = seed.deserialize(serde::de::value::StringDeserializer::<A::Error>::new(self.name))?;
            Ok((value, self.variant))
        }
    }
    impl<'de, A: VariantAccess<'de>> Deserializer<'de> for Rewrap<A> {
        type Error = A::Error;
        fn deserialize_any<W: Visitor<'de>>(self, visitor: W) -> Result<W::Value, A::Error> {
            visitor.visit_enum(self)
        }
        serde::forward_to_deserialize_any! {
            bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string bytes byte_buf option unit
            unit_struct newtype_struct seq tuple tuple_struct map struct enum identifier ignored_any
        }
    }
    T::deserialize(Rewrap { name: name.to_string(), variant })
}

/// Implements [`Variants`] for a `#[derive(Deserialize)]` enum, listing its variant names.
#[macro_export]
macro_rules! derived_variants {
    ($t:ty, [$($name:literal),* $(,)?]) => {
        impl $crate::plugin::Variants for $t {
            const NAMES: &'static [&'static str] = &[$($name),*];
            fn deserialize_variant<'de, V: serde::de::VariantAccess<'de>>(name: &str, v: V) -> Result<Self, V::Error> {
                $crate::plugin::derived_variant(name, v)
            }
        }
    };
}
