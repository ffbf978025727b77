# The dsr binary and its segmentation model in a small image, for deploy/k8s. Build from the repository root:
#   docker build -f deploy/Dockerfile -t segicp-dsr:latest .
FROM rust:1-bookworm AS build
WORKDIR /src
COPY . .
RUN cargo build --release --bin dsr

FROM debian:bookworm-slim
# The model path is compiled in as <repo>/models/segnet.onnx; keep it at the same place.
COPY --from=build /src/target/release/dsr /usr/local/bin/dsr
COPY --from=build /src/models /src/models
WORKDIR /work
ENTRYPOINT []
