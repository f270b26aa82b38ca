# syntax=docker/dockerfile:1
# omnisim: the web service in a small runtime image. SQLite is bundled and the scenarios
# and the dashboard (web/) and the robot catalogue (catalogue/) are embedded in the binary,
# so the image holds the binary alone.
#   docker build -t omnisim .
#   docker run -p 8080:8080 -v omnisim-data:/data omnisim

FROM rust:1.95-bookworm AS build
WORKDIR /src
# Manifests first so the dependency layer is cached across source edits.
COPY Cargo.toml Cargo.lock ./
COPY server ./server
COPY crates ./crates
COPY migrations ./migrations
COPY scenarios ./scenarios
COPY catalogue ./catalogue
COPY web ./web
COPY benches ./benches
RUN cargo build --release --locked --bin omnisim \
    && mkdir -p /out/data \
    && cp target/release/omnisim /out/omnisim

FROM gcr.io/distroless/cc-debian12:nonroot
COPY --from=build /out/omnisim /usr/local/bin/omnisim
COPY --from=build --chown=65532:65532 /out/data /data
WORKDIR /data
# Off loopback the server needs tokens: `docker run -e OMNISIM_TOKENS=lab:write:SECRET ...`
# (or --token-file on a mounted file). Without them it refuses to start rather than serve an
# open API on the network; OMNISIM_INSECURE_NO_AUTH=true overrides that, with a warning.
ENV OMNISIM_ADDR=0.0.0.0:8080 \
    OMNISIM_DB=sqlite:///data/omnisim.db \
    RUST_LOG=info
EXPOSE 8080
VOLUME ["/data"]
USER 65532:65532
HEALTHCHECK --interval=10s --timeout=3s --start-period=5s \
    CMD ["/usr/local/bin/omnisim", "healthcheck", "--addr", "127.0.0.1:8080"]
ENTRYPOINT ["/usr/local/bin/omnisim"]
CMD ["serve"]
