# The course as a class gets it: a single-user image for a JupyterHub (DockerSpawner, Kubernetes) or
# for a student's own machine (docker run -p 8888:8888 IMAGE). It holds the exercises, the chapters and
# kr5lib, never solutions/ or tests/: .dockerignore lets only the student copy of the course (the
# Makefile's COURSE_FILES) into the build, and the last step checks it.
FROM python:3.11-slim-bookworm

ENV PIP_DISABLE_PIP_VERSION_CHECK=1 PIP_NO_CACHE_DIR=1 PYTHONDONTWRITEBYTECODE=1 \
    MPLBACKEND=module://matplotlib_inline.backend_inline PYDEVD_DISABLE_FILE_VALIDATION=1
RUN apt-get update && apt-get install -y --no-install-recommends make tar \
    && rm -rf /var/lib/apt/lists/* \
    && useradd --create-home --uid 1000 --shell /bin/bash student

WORKDIR /srv/kr5-course
# the pinned stack first, so that a change to the course does not reinstall it
COPY environment.txt pyproject.toml README.md ./
RUN python -m venv /opt/kr5 && /opt/kr5/bin/pip install -r environment.txt
COPY . .
RUN /opt/kr5/bin/pip install --no-deps --no-build-isolation . \
    && /opt/kr5/bin/jupyter server extension disable --sys-prefix nbgrader.server_extensions.formgrader \
       nbgrader.server_extensions.course_list nbgrader.server_extensions.validate_assignment \
    && /opt/kr5/bin/jupyter server extension enable --sys-prefix nbgrader.server_extensions.assignment_list \
    && /opt/kr5/bin/jupyter labextension disable --level=sys_prefix @jupyter/nbgrader:formgrader \
       @jupyter/nbgrader:course-list @jupyter/nbgrader:create-assignment @jupyter/nbgrader:validate-assignment \
    && test ! -e solutions && test ! -e tests && test -e exercises/01_dh_parameters.ipynb \
    && cp -r exercises notebooks /home/student/ && chown -R student: /home/student

ENV PATH=/opt/kr5/bin:$PATH
USER student
WORKDIR /home/student
EXPOSE 8888
# On a hub the spawner runs jupyterhub-singleuser; alone, the course's lab
CMD ["jupyter", "lab", "--ip=0.0.0.0", "--port=8888", "--no-browser", \
     "--KernelManager.transport_encryption=auto", "--LabApp.news_url=None", \
     "--LabApp.check_for_updates_class=jupyterlab.NeverCheckForUpdate", \
     "--LabApp.app_settings_dir=/srv/kr5-course/jupyterlab-settings"]
