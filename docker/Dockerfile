# One image for the Ray head, the Ray workers and the jobs (make_dataset, train, evaluate, retrain).
#   CPU:  docker build -f docker/Dockerfile -t rex:cpu .
#   CUDA: docker build -f docker/Dockerfile --build-arg TORCH_INDEX=https://download.pytorch.org/whl/cu126 \
#           --build-arg TORCH_VERSION=2.13.0 -t rex:cuda .
# (the CUDA wheels bundle their CUDA libraries; the host needs the NVIDIA container runtime)
# Offline builds: --build-arg BASE_IMAGE=<a local Debian bookworm image with python3 and pip>
# and wheels in docker/wheelhouse/ (pip download; see docker/wheelhouse/README.md) are
# installed instead of the package indexes. .ci/image-check builds it that way.
ARG BASE_IMAGE=python:3.11.7-slim-bookworm
FROM ${BASE_IMAGE}

ARG TORCH_INDEX=https://download.pytorch.org/whl/cpu
ARG TORCH_VERSION=2.13.0+cpu
# a folder of the build context; wheels in it replace the package indexes
ARG WHEELHOUSE=docker/wheelhouse
ENV PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    PYTHONUNBUFFERED=1 \
    MPLBACKEND=Agg

# libgomp for OR-Tools / torch, curl for health checks; no recommends, lists removed.
# Not pinned to Debian package versions: the archive keeps only the newest build of each
# (a security update removes the pinned one and the build fails); the base image's tag
# fixes the release, apt takes its current fixes.
# hadolint ignore=DL3008
RUN apt-get update \
    && apt-get install -y --no-install-recommends libgomp1 curl \
    && rm -rf /var/lib/apt/lists/*

RUN useradd --create-home --uid 1000 --shell /bin/bash rex
WORKDIR /opt/rex

COPY docker/requirements.txt /tmp/requirements.txt
# the wheelhouse is mounted for this step only: its wheels never become a layer
RUN --mount=type=bind,source=${WHEELHOUSE},target=/tmp/wheelhouse \
    if ls /tmp/wheelhouse/*.whl >/dev/null 2>&1; then \
      pip install --no-index --find-links /tmp/wheelhouse "torch==${TORCH_VERSION}" \
        -r /tmp/requirements.txt; \
    else \
      pip install --index-url "${TORCH_INDEX}" "torch==${TORCH_VERSION}" \
      && pip install -r /tmp/requirements.txt; \
    fi

COPY pyproject.toml README.md ./
COPY rex ./rex
COPY pipeline ./pipeline
COPY jobs ./jobs
COPY configs ./configs
# (the build backend, setuptools, comes from the wheelhouse too when there is one)
RUN --mount=type=bind,source=${WHEELHOUSE},target=/tmp/wheelhouse \
    if ls /tmp/wheelhouse/*.whl >/dev/null 2>&1; then \
      export PIP_NO_INDEX=1 PIP_FIND_LINKS=/tmp/wheelhouse; \
    fi \
    && pip install --no-deps . \
    && mkdir -p /data /runs /mlruns \
    && chown -R rex:rex /opt/rex /data /runs /mlruns

# no git in the image (REX_COMMIT names the commit): GitPython imports quietly, so MLflow's
# look-ups of a run's git commit find none instead of warning on every run
ENV GIT_PYTHON_REFRESH=quiet
USER 1000:1000
# jobs read datasets from /data and write runs to /runs
VOLUME ["/data", "/runs"]
CMD ["python", "jobs/run_all.py", "--out", "/runs/quickstart"]
