"""The payload job: the largest load an arm holds at a target (issue 14, item 2)."""
