//! Importers and writers for drill files.
