"""One module per command: the function that does the command's work and the result
object that holds its numbers and writes its files."""
