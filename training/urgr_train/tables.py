"""A measurement tool's table on stdout: a Markdown table for the docs, or tab-separated lines."""


def print_table(header, rows, markdown=False):
    """header: column names; rows: lists of cell strings."""
    if markdown:
        print("| " + " | ".join(header) + " |")
        print("|" + "---|" * len(header))
        for row in rows:
            print("| " + " | ".join(row) + " |")
    else:
        print("\t".join(header))
        for row in rows:
            print("\t".join(row))
