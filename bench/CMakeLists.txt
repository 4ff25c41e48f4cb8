# Benchmarks land here with the components they measure (see docs/BENCHMARKS.md).
