"""The front end: tokenizer, recursive-descent parser and canonical printer (and, in ``outline``,
btc show's numbered outline and Graphviz DOT)."""

from btlang.parser.parser import decode, parse, parse_file, parse_program
from btlang.parser.printer import format_number, node_label, program_to_text, to_text

__all__ = ["decode", "format_number", "node_label", "parse", "parse_file", "parse_program", "program_to_text",
           "to_text"]
