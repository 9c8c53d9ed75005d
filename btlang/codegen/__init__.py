"""Code generation: Taichi source from btlang trees and the node table."""
