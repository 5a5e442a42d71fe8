"""Pure core of the CV speed advisory (paper §3.2): no boto3, no libsumo, no I/O."""
