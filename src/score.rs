//! The Amazon Last Mile Routing Research Challenge score (`SCORE.md`).
