//! The cross-crate integration tests, one module per topic, linked into a single test binary
//! (one link instead of one per file keeps CI's disk use and build time down).

mod animations;
mod calibration;
mod curved_whisker;
mod distributed_loads;
mod dynamics_follicle;
mod element_kinds;
mod explorer_browser;
mod feasible_region;
mod fig5_k1_bands;
mod fig6_shapes;
mod fig7_external_support;
mod fig8_rs_stiffness;
mod fig9a_relaxed;
mod figure_render;
mod fine_mesh_model;
mod follicle_3d;
mod frame_chains;
mod frames;
mod generic_study;
mod hostile_mutations;
mod luo2021_model;
mod nonlinear_models;
mod pole_contact;
mod receptors;
mod reproduce_paper;
mod reproduce_study_errors;
mod reuse_core;
mod reuse_models;
mod study_designs;
mod study_parquet;
mod study_shards;
mod study_streaming;
mod sweep_solver;
mod vtk_export;
mod whisker_pole;
